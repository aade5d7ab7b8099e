"""Operator modules: the image processing routines a processing server loads by name.

A processing server imports `modules.recipe.operators.<name>` on LOAD-RECIPE-MODULE and drops it
on UNLOAD-RECIPE-MODULE. Each module exposes `OPERATORS`, a map from operator name to a function
`op(inp: OpInput, params: Params) -> OpResult`. The functions that do the work (`canny`,
`detect_lines`, `classify_colour`, ...) are plain numpy/OpenCV functions next to them, which the
vision tasks and the tests call directly.

An operator sees the whole frame (mapped from shared memory, never copied) and the region of
interest it is asked to work on. An image result covers the region; the processing server
places it in a full-frame result image (zero outside the region), so that coordinates stay
those of the grabbed frame along a pipeline. `inp.output()` hands out that region of the result
image in shared memory: an operator that writes into it (OpenCV's `dst=` arguments) saves the
copy of its result.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import cv2
import numpy as np

from modules.recipe.names import NAME, Rect


@dataclass
class OpInput:
    image: np.ndarray  # the whole frame: (H, W, 3) BGR or (H, W) grey, uint8
    roi: Rect  # the region to work on (the whole frame when the request named none)
    extras: list[np.ndarray] = field(default_factory=list)  # further frames (e.g. the previous one)
    meta: dict[str, Any] = field(default_factory=dict)  # t, pan, tilt, image id of the frame
    canvas: Callable[[int], np.ndarray] | None = None  # full-frame result image of `channels`

    @classmethod
    def of(cls, image: np.ndarray, roi: Rect | None = None, **meta: Any) -> OpInput:
        """An input for calling operators directly (tests, tasks): results live in plain arrays."""
        h, w = image.shape[:2]
        return cls(image, roi or (0, 0, w, h), meta=meta)

    @property
    def region(self) -> np.ndarray:
        x, y, w, h = self.roi
        return self.image[y : y + h, x : x + w]

    def grey(self) -> np.ndarray:
        """The region in grey levels (a view when the frame is grey already)."""
        reg = self.region
        return reg if reg.ndim == 2 else cv2.cvtColor(reg, cv2.COLOR_BGR2GRAY)

    def output(self, channels: int = 1) -> np.ndarray:
        """Where to write an image result: the region of a zeroed full-frame result image."""
        if channels not in (1, 3):
            raise ValueError(f"result images have 1 or 3 channels, not {channels}")
        h, w = self.image.shape[:2]
        full = (
            self.canvas(channels)
            if self.canvas is not None
            else np.zeros((h, w) if channels == 1 else (h, w, 3), np.uint8)
        )
        x, y, rw, rh = self.roi
        return full[y : y + rh, x : x + rw]


@dataclass
class OpResult:
    image: np.ndarray | None = None  # region-sized uint8 result (ideally the view `output()` gave)
    roi: Rect | None = None  # a region of interest of the input frame
    data: dict[str, Any] = field(default_factory=dict)


class Params:
    """An operator's parameters, read with types and ranges; unknown names are an error."""

    def __init__(self, operator: str, raw: Any) -> None:
        if raw is None:
            raw = {}
        if not isinstance(raw, dict):
            raise ValueError(f"{operator}: params must be a map, got {type(raw).__name__}")
        self.operator = operator
        self.raw = raw
        self._read: set[str] = set()

    def num(self, key: str, default: float, lo: float, hi: float) -> float:
        v = self._get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (lo <= v <= hi):
            raise ValueError(f"{self.operator}: {key} must be a number in [{lo}, {hi}], got {v!r:.40}")
        return float(v)

    def int(self, key: str, default: int, lo: int, hi: int) -> int:
        v = self._get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
            raise ValueError(f"{self.operator}: {key} must be an integer in [{lo}, {hi}], got {v!r:.40}")
        return v

    def choice(self, key: str, default: str, choices: tuple[str, ...]) -> str:
        v = self._get(key, default)
        if v not in choices:
            raise ValueError(f"{self.operator}: {key} must be one of {list(choices)}, got {v!r:.40}")
        return str(v)

    def vector(self, key: str, n: int, default: tuple[float, ...] | None = None) -> tuple[float, ...]:
        v = self._get(key, default)
        if v is None:
            raise ValueError(f"{self.operator}: {key} is required ({n} numbers)")
        if not isinstance(v, (list, tuple)) or len(v) != n or not all(_finite(x) for x in v):
            raise ValueError(f"{self.operator}: {key} must be a list of {n} finite numbers, got {v!r:.60}")
        return tuple(float(x) for x in v)

    def segments(self, key: str, limit: int = 500) -> np.ndarray:
        """A list of line segments [[x1, y1, x2, y2], ...] (or one segment) as an (N, 4) float array."""
        v = self._get(key, None)
        if isinstance(v, (list, tuple)) and len(v) == 4 and all(_finite(x) for x in v):
            v = [v]
        if not isinstance(v, (list, tuple)) or len(v) > limit:
            raise ValueError(
                f"{self.operator}: {key} must be a list of at most {limit} segments [x1, y1, x2, y2]"
            )
        for s in v:
            if not isinstance(s, (list, tuple)) or len(s) != 4 or not all(_finite(x) for x in s):
                raise ValueError(f"{self.operator}: {key}: each segment is [x1, y1, x2, y2], got {s!r:.60}")
        return np.array(v, dtype=float).reshape(-1, 4)

    def text(self, key: str, default: str | None = None) -> str:
        v = self._get(key, default)
        if not isinstance(v, str) or not v or len(v) > 64:
            raise ValueError(f"{self.operator}: {key} must be a non-empty name, got {v!r:.40}")
        return v

    def done(self) -> None:
        unknown = set(self.raw) - self._read
        if unknown:
            raise ValueError(
                f"{self.operator}: unknown parameters "
                f"{sorted(map(str, unknown))} (known: {sorted(self._read)})"
            )

    def _get(self, key: str, default: Any) -> Any:
        self._read.add(key)
        return self.raw.get(key, default)


Operator = Callable[[OpInput, Params], OpResult]


def _finite(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and bool(np.isfinite(x))


# Operator modules built on the vision tasks live with them (the tasks use the operators here).
ELSEWHERE = {"recognition": "modules.recipe.tasks.recognition"}


def load(name: str) -> dict[str, Operator]:
    """Import operator module `name` and return its operators (LOAD-RECIPE-MODULE)."""
    if not isinstance(name, str) or not NAME.match(name):
        raise ValueError(f"bad operator module name {name!r:.40} (lower-case letters, digits, _)")
    path = ELSEWHERE.get(name, f"{__name__}.{name}")
    try:
        mod = importlib.import_module(path)
    except ModuleNotFoundError as exc:
        if exc.name == path:
            raise ValueError(f"no operator module {name!r} in modules/recipe/operators") from None
        raise
    ops = getattr(mod, "OPERATORS", None)
    if not isinstance(ops, dict) or not all(isinstance(k, str) and callable(v) for k, v in ops.items()):
        raise ValueError(f"{name} is not an operator module (it has no OPERATORS map)")
    return dict(ops)


def plain(data: Any, operator: str = "operator") -> Any:
    """An operator's result data as what msgpack carries (numpy scalars and arrays converted)."""
    if data is None or isinstance(data, (str, bool, int, float, bytes)):
        return data
    if isinstance(data, np.generic):
        return data.item()
    if isinstance(data, np.ndarray):
        return data.tolist()
    if isinstance(data, (list, tuple)):
        return [plain(v, operator) for v in data]
    if isinstance(data, dict):
        return {str(k): plain(v, operator) for k, v in data.items()}
    raise ValueError(
        f"{operator} returned data of type {type(data).__name__}, which cannot travel on the bus"
    )


def clip_rect(x: float, y: float, w: float, h: float, width: int, height: int) -> Rect | None:
    """The part of a rectangle inside a width x height frame, or None when nothing is left."""
    x0, y0 = max(int(np.floor(x)), 0), max(int(np.floor(y)), 0)
    x1, y1 = min(int(np.ceil(x + w)), width), min(int(np.ceil(y + h)), height)
    if x1 <= x0 or y1 <= y0:
        return None
    return (x0, y0, x1 - x0, y1 - y0)
