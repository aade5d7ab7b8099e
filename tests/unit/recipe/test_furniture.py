"""Recognizing wolfram-shelf and desks from erroneous pose estimates (book §6.4.2, Fig. 6.11).

Images are rendered from the TRUE pose; the recognizer gets an estimate off by σ = 10 cm, 10 cm,
3° (drawn from that Gaussian). Figures are printed (pytest -s) and asserted with honest bounds:
over several seeds recognition ran at 90-100 % and cut the mean position error from ~12 cm to
~2-4 cm, the heading error from ~2.3° to ~0.4°.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import yaml

from maps.satd import MAP_DIR, SatdMap
from modules.recipe.operators import OpInput, Params, load
from modules.recipe.operators.edges import canny
from modules.recipe.operators.lines import hough_lines, support
from modules.recipe.tasks.camera import CameraModel
from modules.recipe.tasks.furniture import Occluders, model_edges, predict, recognize_furniture
from world.camera import CameraRenderer, CameraView

SIGMA = (0.10, 0.10, math.radians(3.0))
SHELF_FRONT = (12.13, 17.0)


def a111_viewpoints(
    satd: SatdMap, n: int, rng: np.random.Generator
) -> list[tuple[tuple[float, float, float], float]]:
    """Free poses in A-111 facing the shelf (±8°), with tilts the head might have."""
    out = []
    while len(out) < n:
        x, y = rng.uniform(9.0, 10.3), rng.uniform(14.5, 19.5)
        if any(
            fx0 - 0.3 < x < fx1 + 0.3 and fy0 - 0.3 < y < fy1 + 0.3
            for fx0, fy0, fx1, fy1 in (
                satd.furniture[f].footprint() for f in ("meeting-table", "wolfram-desk")
            )
        ):
            continue
        heading = math.atan2(SHELF_FRONT[1] - y, SHELF_FRONT[0] - x) + rng.normal(0.0, math.radians(8.0))
        out.append(((x, y, heading), float(rng.uniform(-0.05, 0.15))))
    return out


def run(renderer: CameraRenderer, satd: SatdMap, doors, seed: int, n: int = 20):
    rng = np.random.default_rng(seed)
    rows = []
    for true, tilt in a111_viewpoints(satd, n, rng):
        est = tuple(np.array(true) + rng.normal(0.0, 1.0, 3) * SIGMA)
        img = renderer.render(CameraView(*true, 0.0, tilt), doors, [], [], light=float(rng.uniform(0.7, 1.3)))
        r = recognize_furniture(img, satd, "wolfram-shelf", est, SIGMA, 0.0, tilt)
        rows.append((true, est, r))
    return rows


def errors(true, pose) -> tuple[float, float]:
    return math.hypot(pose[0] - true[0], pose[1] - true[1]), abs(
        math.degrees(math.remainder(pose[2] - true[2], 2 * math.pi))
    )


@pytest.mark.parametrize("seed", [0])
def test_shelf_recognition_from_20_viewpoints_in_a111(renderer, satd, doors, seed):
    rows = run(renderer, satd, doors, seed)
    hits = [(t, e, r) for t, e, r in rows if r.recognized]
    rate = len(hits) / len(rows)
    before = np.array([errors(t, e) for t, e, _ in hits])
    after = np.array([errors(t, r.pose) for t, _, r in hits])
    print(
        f"\nwolfram-shelf, seed {seed}: recognized {len(hits)}/{len(rows)} ({rate:.0%}); "
        f"position error {100 * before[:, 0].mean():.1f} -> {100 * after[:, 0].mean():.1f} cm (mean), "
        f"max {100 * after[:, 0].max():.1f} cm; "
        f"heading error {before[:, 1].mean():.2f} -> {after[:, 1].mean():.2f}° (mean), "
        f"max {after[:, 1].max():.2f}°; confidence {np.mean([r.confidence for *_, r in hits]):.2f}"
    )
    assert rate >= 0.85
    assert after[:, 0].mean() < 0.06 and after[:, 0].mean() < 0.6 * before[:, 0].mean()
    assert after[:, 1].mean() < 1.0 and after[:, 1].mean() < 0.5 * before[:, 1].mean()
    assert after[:, 0].max() < 0.25 and after[:, 1].max() < 3.0


def test_no_shelf_no_recognition(satd, doors):
    with open(MAP_DIR / "a-wing.yaml", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["furniture"] = [f for f in data["furniture"] if f["name"] != "wolfram-shelf"]
    bare = CameraRenderer(SatdMap(data), seed=5)
    rows = run(bare, satd, doors, seed=11, n=12)
    false = [r for *_, r in rows if r.recognized]
    print(f"\nwithout the shelf: recognized {len(false)}/{len(rows)} (false positives)")
    assert len(false) <= 1
    assert all(r.confidence < 0.5 for *_, r in rows)


def test_desks_from_their_approach_poses(renderer, satd, doors):
    rng = np.random.default_rng(2)
    desks = [f for f in satd.furniture.values() if f.category == "desk"]
    hits, before, after = 0, [], []
    for desk in desks:
        for distance, tilt in ((1.0, -0.35), (1.6, -0.25)):
            ax, ay, ath = desk.approach_pose(distance)
            true = (ax, ay, ath + rng.normal(0.0, 0.1))
            est = tuple(np.array(true) + rng.normal(0.0, 1.0, 3) * SIGMA)
            img = renderer.render(
                CameraView(*true, 0.0, tilt), doors, [], [], light=float(rng.uniform(0.7, 1.3))
            )
            r = recognize_furniture(img, satd, desk.name, est, SIGMA, 0.0, tilt)
            if r.recognized:
                hits += 1
                before.append(errors(true, est)[0])
                after.append(errors(true, r.pose)[0])
    n = 2 * len(desks)
    print(
        f"\ndesks: recognized {hits}/{n}; "
        f"position error {100 * np.mean(before):.1f} -> {100 * np.mean(after):.1f} cm (mean)"
    )
    assert hits >= 0.8 * n
    assert np.mean(after) < 0.04


def test_predicted_edges_respect_visibility(satd):
    cam = CameraModel()
    shelf = satd.furniture["wolfram-shelf"]
    occ = Occluders(satd)
    front = predict(model_edges(shelf), (9.6, 17.0, 0.0), 0.0, 0.0, cam, occ)
    names = {p.edge.name for p in front}
    assert {"shelf south-west vertical", "shelf north-west vertical", "shelf west top"} <= names
    assert not any("east" in n.split()[1] for n in names)  # the back edges are hidden
    behind = predict(model_edges(shelf), (9.6, 17.0, math.pi), 0.0, 0.0, cam, occ)
    assert behind == []  # looking away
    hallway = predict(model_edges(shelf), (12.0, 11.0, math.pi / 2), 0.0, 0.0, cam, occ)
    assert hallway == []  # behind the A-111 wall


def test_bad_arguments_are_refused(renderer, satd, doors):
    img = renderer.render(CameraView(9.6, 17.0, 0.0), doors, [], [], light=1.0)
    with pytest.raises(ValueError, match="unknown furniture"):
        recognize_furniture(img, satd, "no-such-shelf", (9.6, 17.0, 0.0), SIGMA)
    with pytest.raises(ValueError, match="sigma"):
        recognize_furniture(img, satd, "wolfram-shelf", (9.6, 17.0, 0.0), (0.1, -1.0, 0.1))
    r = recognize_furniture(img, satd, "wolfram-shelf", (9.6, 17.0, math.pi), SIGMA)
    assert not r.recognized and "not in view" in r.reason


def test_predicted_edges_of_the_shelf_lie_on_its_image_edges(satd):
    """predict_edges: the longest outline edge first, with its region; detected lines cover it."""
    view = CameraView(9.6, 16.2, math.atan2(17.0 - 16.2, 12.13 - 9.6))
    img = CameraRenderer(satd, seed=2).render(view, {n: math.pi / 2 for n in satd.doors}, [], [], light=1.0)
    out = load("recognition")["predict_edges"](
        OpInput.of(img, pan=0.0, tilt=0.0),
        Params("predict_edges", {"furniture": "wolfram-shelf", "pose": [view.x, view.y, view.heading]}),
    )
    line, lines = np.array(out.data["line"]), np.array(out.data["lines"])
    lengths = np.hypot(lines[:, 2] - lines[:, 0], lines[:, 3] - lines[:, 1])
    assert len(lines) >= 3 and np.hypot(line[2] - line[0], line[3] - line[1]) >= 0.9 * lengths.max()
    x, _, w, _ = out.roi
    assert x <= min(line[0], line[2]) and x + w >= max(line[0], line[2])
    cover, _ = support(line[None], hough_lines(canny(cv2.cvtColor(img, cv2.COLOR_BGR2GRAY), 15, 40)))
    assert cover[0] > 0.7
