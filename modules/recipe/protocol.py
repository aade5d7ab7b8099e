"""Control messages of a processing server (`rhino/recipe_<name>/srv/control`), parsed.

The capture server sends them; anything else that sends one gets the same checks: a message
that does not parse is refused with the reason before it reaches the control scheduler.

    {op: load, module}                 LOAD-RECIPE-MODULE
    {op: unload, module}               UNLOAD-RECIPE-MODULE
    {op: modules}                      what is loaded
    {op: process, operator, frame: {slot, height, width, channels}, roi: [x, y, w, h] | null,
     extras: [frame, ...], output: slot | null, params: {...}, meta: {t, pan, tilt, image}}
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from modules.recipe.names import NAME, Rect

MAX_EXTRAS = 4


@dataclass(frozen=True)
class FrameRef:
    slot: int
    height: int
    width: int
    channels: int

    def as_dict(self) -> dict[str, int]:
        return {"slot": self.slot, "height": self.height, "width": self.width, "channels": self.channels}


@dataclass(frozen=True)
class Load:
    module: str


@dataclass(frozen=True)
class Unload:
    module: str


@dataclass(frozen=True)
class Modules:
    pass


@dataclass(frozen=True)
class Process:
    operator: str
    frame: FrameRef
    roi: Rect | None
    extras: tuple[FrameRef, ...]
    output: int | None
    params: dict[str, Any] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)


Control = Load | Unload | Modules | Process


def _int(v: Any, what: str, lo: int = 0, hi: int = 1 << 30) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or not (lo <= v <= hi):
        raise ValueError(f"{what} must be an integer in [{lo}, {hi}], got {v!r:.30}")
    return v


def _name(v: Any, what: str) -> str:
    if not isinstance(v, str) or not NAME.match(v):
        raise ValueError(f"bad {what} {v!r:.40} (lower-case letters, digits and _; at most 32)")
    return v


def parse_frame(raw: Any) -> FrameRef:
    if not isinstance(raw, dict):
        raise ValueError("a frame is a map {slot, height, width, channels}")
    ref = FrameRef(
        _int(raw.get("slot"), "frame.slot"),
        _int(raw.get("height"), "frame.height", 1, 4096),
        _int(raw.get("width"), "frame.width", 1, 4096),
        _int(raw.get("channels"), "frame.channels", 1, 3),
    )
    if ref.channels == 2:
        raise ValueError("frame.channels must be 1 or 3")
    return ref


def parse_control(args: Any) -> Control:
    if not isinstance(args, dict):
        raise ValueError("a control message is a map with an 'op'")
    op = args.get("op")
    if op == "load":
        return Load(_name(args.get("module"), "module name"))
    if op == "unload":
        return Unload(_name(args.get("module"), "module name"))
    if op == "modules":
        return Modules()
    if op != "process":
        raise ValueError(f"unknown op {op!r:.30} (load, unload, modules, process)")
    frame = parse_frame(args.get("frame"))
    roi = args.get("roi")
    if roi is not None:
        if not isinstance(roi, (list, tuple)) or len(roi) != 4:
            raise ValueError("roi must be [x, y, w, h] or null")
        x, y, w, h = (_int(v, "roi value", 0, 4096) for v in roi)
        if w == 0 or h == 0 or x + w > frame.width or y + h > frame.height:
            raise ValueError(f"roi {list(roi)} does not lie inside the {frame.width}x{frame.height} frame")
        roi = (x, y, w, h)
    extras = args.get("extras") or []
    if not isinstance(extras, (list, tuple)) or len(extras) > MAX_EXTRAS:
        raise ValueError(f"extras must be a list of at most {MAX_EXTRAS} frames")
    output = args.get("output")
    params, meta = args.get("params") or {}, args.get("meta") or {}
    if not isinstance(params, dict) or not isinstance(meta, dict):
        raise ValueError("params and meta must be maps")
    for k in ("pan", "tilt", "t"):
        if k in meta and (
            isinstance(meta[k], bool) or not isinstance(meta[k], (int, float)) or not math.isfinite(meta[k])
        ):
            raise ValueError(f"meta.{k} must be a finite number")
    return Process(
        _name(args.get("operator"), "operator name"),
        frame,
        roi,
        tuple(parse_frame(e) for e in extras),
        None if output is None else _int(output, "output slot"),
        params,
        meta,
    )
