"""Images in shared memory: one segment of fixed-size slots, owned by the capture server.

The capture server writes each grabbed frame once into a free slot; processing servers map the
same segment and read the frame in place (a numpy view, no copy), and write image results into
a slot the capture server hands them with the request. Only slot numbers and shapes travel on
the bus. The capture server decides which slot holds what (`SlotStore`): a slot in use by a
running request is pinned, the least recently used unpinned slot is recycled when none is free.

The segment is a POSIX shared-memory object (a file in /dev/shm) mapped with `mmap`. Not
`multiprocessing.shared_memory`: before Python 3.13 every process that merely attaches to a
segment registers it with its resource tracker, which unlinks it when that process exits — a
crashed processing server would take the capture server's images with it.
"""

from __future__ import annotations

import mmap
import os
import re
from collections import OrderedDict
from pathlib import Path

import numpy as np

from tcx.process import pid_alive

SHM_DIR = Path("/dev/shm")
SEGMENT_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,200}$")
PREFIX = "rhino-recipe-"


class StoreFull(ValueError):
    """Every slot holds an image that a running request still uses (the caller is told why)."""


class Segment:
    """A named shared-memory segment, created (and later unlinked) by its owner or attached to."""

    def __init__(self, name: str, size: int = 0, create: bool = False) -> None:
        if not SEGMENT_NAME.match(name):
            raise ValueError(f"bad shared-memory segment name {name!r:.40}")
        self.name = name
        self.path = SHM_DIR / name
        flags = os.O_RDWR | (os.O_CREAT | os.O_EXCL if create else 0)
        try:
            fd = os.open(self.path, flags, 0o600)
        except FileNotFoundError:
            raise ValueError(f"no shared-memory segment {name!r} (is its capture server running?)") from None
        try:
            if create:
                os.ftruncate(fd, size)
            self.size = os.fstat(fd).st_size
            if self.size == 0:
                raise ValueError(f"shared-memory segment {name!r} is empty")
            self.map = mmap.mmap(fd, self.size)
        finally:
            os.close(fd)

    def array(self, offset: int, shape: tuple[int, ...]) -> np.ndarray:
        """A uint8 view of part of the segment (no copy)."""
        n = int(np.prod(shape))
        return np.frombuffer(self.map, dtype=np.uint8, count=n, offset=offset).reshape(shape)

    def close(self) -> None:
        try:
            self.map.close()
        except BufferError:  # a view is still alive somewhere: the mapping goes with the process
            pass

    def unlink(self) -> None:
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass


def remove_stale_segments(prefix: str = PREFIX) -> list[str]:
    """Unlink segments left by capture servers that died without cleaning up (name ends in a pid)."""
    removed = []
    for path in SHM_DIR.glob(f"{prefix}*"):
        pid = path.name.removeprefix(prefix).split("-")[0]
        if pid.isdigit() and not pid_alive(int(pid)):
            path.unlink(missing_ok=True)
            removed.append(path.name)
    return removed


def frame_shape(height: int, width: int, channels: int) -> tuple[int, ...]:
    return (height, width) if channels == 1 else (height, width, channels)


class SlotReader:
    """A processing server's view of the capture server's segment."""

    def __init__(self, name: str, slot_bytes: int) -> None:
        if slot_bytes <= 0:
            raise ValueError("slot_bytes must be positive")
        self.segment = Segment(name)
        self.slot_bytes = slot_bytes
        self.slots = self.segment.size // slot_bytes
        if self.slots == 0:
            raise ValueError(f"segment {name!r} ({self.segment.size} bytes) holds no {slot_bytes}-byte slot")

    def frame(self, slot: int, height: int, width: int, channels: int, writable: bool = False) -> np.ndarray:
        """The image in `slot`, mapped: (H, W) or (H, W, 3) uint8; read-only unless `writable`
        (an operator must not change a stored image another request may be reading)."""
        if not (0 <= slot < self.slots):
            raise ValueError(f"slot {slot} out of range (0..{self.slots - 1})")
        if height <= 0 or width <= 0 or channels not in (1, 3) or height * width * channels > self.slot_bytes:
            raise ValueError(f"bad frame shape {height}x{width}x{channels} for {self.slot_bytes}-byte slots")
        view = self.segment.array(slot * self.slot_bytes, frame_shape(height, width, channels))
        view.flags.writeable = writable
        return view

    def close(self) -> None:
        self.segment.close()


class SlotStore(SlotReader):
    """The capture server's segment: slot allocation, pinning, recycling, and the one copy in."""

    def __init__(self, name: str, slots: int, slot_bytes: int) -> None:
        if slots <= 0 or slot_bytes <= 0:
            raise ValueError("slots and slot_bytes must be positive")
        Segment(name, slots * slot_bytes, create=True).close()  # create, then map like a reader
        super().__init__(name, slot_bytes)
        self.owner: list[int | None] = [None] * self.slots  # image id per slot
        self.pins = [0] * self.slots
        self._recent: OrderedDict[int, None] = OrderedDict()  # used slots, least recent first
        self.bytes_copied = 0  # camera frames written into the segment
        self.frames_copied = 0

    def allocate(self) -> tuple[int, int | None]:
        """A slot for a new image, and the id of the image it held before (recycled) if any."""
        for slot, owner in enumerate(self.owner):
            if owner is None and self.pins[slot] == 0:
                return self._take(slot), None
        for slot in self._recent:
            if self.pins[slot] == 0:
                old = self.owner[slot]
                return self._take(slot), old
        raise StoreFull(f"image store full: all {self.slots} slots are in use by running requests")

    def _take(self, slot: int) -> int:
        self.owner[slot] = -1  # reserved until `assign`
        self._recent.pop(slot, None)
        self._recent[slot] = None
        return slot

    def assign(self, slot: int, image_id: int) -> None:
        self.owner[slot] = image_id

    def release(self, slot: int) -> None:
        """Give a slot back (a reserved result slot the operator did not use)."""
        self.owner[slot] = None
        self._recent.pop(slot, None)

    def touch(self, slot: int) -> None:
        self._recent.move_to_end(slot)

    def pin(self, slot: int) -> None:
        self.pins[slot] += 1

    def unpin(self, slot: int) -> None:
        self.pins[slot] = max(0, self.pins[slot] - 1)

    def write(self, slot: int, data: bytes | memoryview) -> None:
        """Copy a frame's bytes into its slot: the one copy a frame costs on its way in."""
        n = len(data)
        if n > self.slot_bytes:
            raise ValueError(f"frame of {n} bytes does not fit a {self.slot_bytes}-byte slot")
        off = slot * self.slot_bytes
        self.segment.map[off : off + n] = data
        self.bytes_copied += n
        self.frames_copied += 1

    def close(self) -> None:
        super().close()
        self.segment.unlink()
