"""The vision tasks as operators: furniture recognition, predicted edges, the letter colour checks.

They need the SATD map (the furniture's geometry): loaded once per process, by name.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from maps.satd import MapError, SatdMap
from modules.recipe.operators import OpInput, OpResult, Params
from modules.recipe.operators.colour import HUE_BANDS
from modules.recipe.tasks.camera import CameraModel
from modules.recipe.tasks.furniture import model_edges, occluders_of, predict, recognize_furniture, rois
from modules.recipe.tasks.letter import check_letter_colour, letters_on_desk
from tcx.params import system_map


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
        satd = _map(p.text("map", system_map()))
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


def _predict_edges(inp: OpInput, p: Params) -> OpResult:
    """The edges of `furniture` the camera should see from the estimated `pose`, longest outline
    edge first, each with its region of interest for the pose uncertainty `sigma` (the lines
    FIND-A-PREDICTED-LINE looks for)."""
    name = p.text("furniture")
    pose, sigma, pan, tilt, satd = _pose_args(inp, p)
    p.done()
    if name not in satd.furniture:
        raise ValueError(f"predict_edges: unknown furniture {name!r}")
    cam = CameraModel(width=inp.image.shape[1], height=inp.image.shape[0])
    preds = predict(model_edges(satd.furniture[name]), pose, pan, tilt, cam, occluders_of(satd))
    preds.sort(key=lambda pe: (pe.crease, -pe.length))
    regions = rois(preds, pose, sigma, pan, tilt, cam)
    lines = [np.round(pe.segment, 1).tolist() for pe in preds]
    return OpResult(
        roi=regions[0] if regions else None,
        data={
            "lines": lines,
            "line": lines[0] if lines else None,
            "rois": [list(r) if r else None for r in regions],
        },
    )


def _desk_letters(inp: OpInput, p: Params) -> OpResult:
    """The coloured letters on the top of `desk`, wherever on it they lie; given the `colour`
    of the letter to be loaded, the verdict: expected (one of them has it), other (letters are
    there, none of that colour) or none (no letter seen)."""
    pose, sigma, pan, tilt, satd = _pose_args(inp, p)
    desk = p.text("desk")
    expected = p.choice("colour", "", ("", *HUE_BANDS))
    p.done()
    if desk not in satd.furniture:
        raise ValueError(f"desk_letters: unknown desk {desk!r}")
    if inp.image.ndim != 3:
        raise ValueError("desk_letters needs a colour image (grab with colour: true)")
    seen = letters_on_desk(inp.image, satd.furniture[desk], pose, sigma, pan, tilt).to_dict()
    if expected:
        seen["verdict"] = (
            "none" if not seen["colours"] else "expected" if expected in seen["colours"] else "other"
        )
    return OpResult(data=seen)


OPERATORS = {
    "find_furniture": _find_furniture,
    "letter_colour": _letter_colour,
    "predict_edges": _predict_edges,
    "desk_letters": _desk_letters,
}
