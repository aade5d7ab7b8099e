"""The vision tasks as operators: furniture recognition and the letter colour check.

They need the SATD map (the furniture's geometry): loaded once per process, by name.
"""

from __future__ import annotations

import math
from functools import lru_cache

from maps.satd import MapError, SatdMap
from modules.recipe.operators import OpInput, OpResult, Params
from modules.recipe.tasks.furniture import recognize_furniture
from modules.recipe.tasks.letter import check_letter_colour


@lru_cache(maxsize=2)
def _map(name: str) -> SatdMap:
    return SatdMap.load(name)


def _pose_args(inp: OpInput, p: Params) -> tuple[tuple[float, ...], tuple[float, ...], float, float, SatdMap]:
    pose = p.vector("pose", 3)
    sigma = p.vector("sigma", 3, (0.1, 0.1, math.radians(3.0)))
    if min(sigma) <= 0:
        raise ValueError(f"{p.operator}: sigma must be positive (m, m, rad)")
    pan = p.num("pan", float(inp.meta.get("pan", 0.0)), -math.pi, math.pi)
    tilt = p.num("tilt", float(inp.meta.get("tilt", 0.0)), -math.pi / 2, math.pi / 2)
    try:
        satd = _map(p.text("map", "a-wing"))
    except MapError as exc:
        raise ValueError(f"{p.operator}: {exc}") from None
    return pose, sigma, pan, tilt, satd


def _find_furniture(inp: OpInput, p: Params) -> OpResult:
    """Recognize `furniture` in the whole frame from the estimated `pose` (x, y, θ) and `sigma`."""
    name = p.text("furniture")
    pose, sigma, pan, tilt, satd = _pose_args(inp, p)
    p.done()
    result = recognize_furniture(inp.image, satd, name, pose, sigma, pan, tilt)
    return OpResult(data=result.to_dict())


def _letter_colour(inp: OpInput, p: Params) -> OpResult:
    """The colour of the letter at `position` (x, y, z), or on `desk` (its centre, at its height)."""
    pose, sigma, pan, tilt, satd = _pose_args(inp, p)
    if "desk" in p.raw:
        desk = p.text("desk")
        if desk not in satd.furniture:
            raise ValueError(f"letter_colour: unknown desk {desk!r}")
        f = satd.furniture[desk]
        position = (f.pose[0], f.pose[1], f.size[2])
    else:
        position = p.vector("position", 3)
    p.done()
    if inp.image.ndim != 3:
        raise ValueError("letter_colour needs a colour image (grab with colour: true)")
    return OpResult(data=check_letter_colour(inp.image, position, pose, sigma, pan, tilt).to_dict())


OPERATORS = {"find_furniture": _find_furniture, "letter_colour": _letter_colour}
