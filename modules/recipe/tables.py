"""The image table and the ROI table: the indices plans pass around (book §3.1.4).

GRAB-IMAGE sets its fluent to an image index, PROCESS-IMAGE takes an image or ROI index and
returns new ones: plans never hold pixels. An image entry names the shared-memory slot its
pixels live in; a recycled slot takes its image (and that image's ROIs) out of the tables, so a
stale index gets a clear error rather than someone else's pixels.
"""

from __future__ import annotations

import itertools
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

from modules.recipe.store import SlotStore


@dataclass
class ImageEntry:
    id: int
    slot: int
    height: int
    width: int
    channels: int
    t: float
    pan: float
    tilt: float
    source: str  # "camera" or "<server>:<operator>"
    parent: int | None = None  # the image a result was computed from

    def ref(self) -> dict[str, int]:
        """What a processing server needs to map the image."""
        return {"slot": self.slot, "height": self.height, "width": self.width, "channels": self.channels}

    def describe(self) -> dict[str, Any]:
        return {
            "image": self.id,
            "width": self.width,
            "height": self.height,
            "channels": self.channels,
            "t": self.t,
            "pan": self.pan,
            "tilt": self.tilt,
            "source": self.source,
            "parent": self.parent,
        }


@dataclass(frozen=True)
class RoiEntry:
    id: int
    image: int
    x: int
    y: int
    w: int
    h: int

    @property
    def rect(self) -> tuple[int, int, int, int]:
        return (self.x, self.y, self.w, self.h)

    def describe(self) -> dict[str, Any]:
        return {"roi": self.id, "image": self.image, "x": self.x, "y": self.y, "w": self.w, "h": self.h}


class Tables:
    """Images (in `store`'s slots) and ROIs on them, by index."""

    def __init__(self, store: SlotStore, max_rois: int = 512) -> None:
        self.store = store
        self.images: dict[int, ImageEntry] = {}
        self.rois: OrderedDict[int, RoiEntry] = OrderedDict()
        self.max_rois = max_rois
        self._image_ids = itertools.count(1)
        self._roi_ids = itertools.count(1)

    # ------------------------------------------------------------------ images
    def reserve(self) -> int:
        """A slot for a new image (recycling the least recently used one, dropping its entry)."""
        slot, old = self.store.allocate()
        if old is not None and old >= 0:
            self._drop(old)
        return slot

    def add(
        self,
        slot: int,
        height: int,
        width: int,
        channels: int,
        t: float,
        pan: float,
        tilt: float,
        source: str,
        parent: int | None = None,
    ) -> ImageEntry:
        entry = ImageEntry(next(self._image_ids), slot, height, width, channels, t, pan, tilt, source, parent)
        self.images[entry.id] = entry
        self.store.assign(slot, entry.id)
        return entry

    def image(self, image_id: Any) -> ImageEntry:
        if isinstance(image_id, bool) or not isinstance(image_id, int):
            raise ValueError(f"an image index is an integer, got {image_id!r:.30}")
        entry = self.images.get(image_id)
        if entry is None:
            raise ValueError(
                f"no image {image_id} (never grabbed, or its slot was recycled: "
                f"the store keeps the last {self.store.slots} images)"
            )
        self.store.touch(entry.slot)
        return entry

    def _drop(self, image_id: int) -> None:
        self.images.pop(image_id, None)
        for rid in [r.id for r in self.rois.values() if r.image == image_id]:
            del self.rois[rid]

    # ------------------------------------------------------------------ regions of interest
    def add_roi(self, image_id: Any, x: Any, y: Any, w: Any, h: Any) -> RoiEntry:
        """An ROI on an image; it must lie inside the image (it is not silently clipped)."""
        img = self.image(image_id)
        vals = (x, y, w, h)
        if not all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            raise ValueError(f"x, y, w, h must be integers (pixels), got {vals!r:.60}")
        if w <= 0 or h <= 0 or x < 0 or y < 0 or x + w > img.width or y + h > img.height:
            raise ValueError(
                f"ROI x={x} y={y} w={w} h={h} does not lie inside image {img.id} ({img.width}x{img.height})"
            )
        entry = RoiEntry(next(self._roi_ids), img.id, x, y, w, h)
        self.rois[entry.id] = entry
        while len(self.rois) > self.max_rois:
            self.rois.popitem(last=False)
        return entry

    def roi(self, roi_id: Any) -> RoiEntry:
        if isinstance(roi_id, bool) or not isinstance(roi_id, int):
            raise ValueError(f"an ROI index is an integer, got {roi_id!r:.30}")
        entry = self.rois.get(roi_id)
        if entry is None:
            raise ValueError(f"no ROI {roi_id} (unknown, or its image was recycled)")
        return entry
