"""Checking a letter's colour on a desk before loading it, under the renderer's light changes."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modules.recipe.tasks.letter import check_letter_colour
from world.camera import CameraView, ItemView

COLOURS = ("red", "yellow", "green", "blue")
SIGMA = (0.10, 0.10, math.radians(3.0))


def test_letter_colour_is_right_in_at_least_95_percent(renderer, satd, doors):
    """Every desk, the four colours, lights 0.7..1.3, the letter anywhere on the desk, a pose
    estimate off by σ = 10 cm / 3°: the robot at the desk's approach pose, camera tilted down."""
    rng = np.random.default_rng(0)
    right = total = 0
    confidences = []
    for desk in (f for f in satd.furniture.values() if f.category == "desk"):
        x0, y0, x1, y1 = desk.footprint()
        z = desk.size[2]
        for colour in COLOURS:
            for light in (0.7, 1.0, 1.3):
                lx, ly = rng.uniform(x0 + 0.2, x1 - 0.2), rng.uniform(y0 + 0.15, y1 - 0.15)
                ax, ay, _ = desk.approach_pose(satd.approach_distance + rng.uniform(-0.1, 0.3))
                true = (ax + rng.normal(0, 0.05), ay + rng.normal(0, 0.05), 0.0)
                true = (true[0], true[1], math.atan2(ly - true[1], lx - true[0]) + rng.normal(0, 0.05))
                est = tuple(np.array(true) + rng.normal(0.0, 1.0, 3) * SIGMA)
                img = renderer.render(
                    CameraView(*true, 0.0, -0.5),
                    doors,
                    [ItemView("letter", "letter", colour, lx, ly, z)],
                    [],
                    light=light,
                )
                r = check_letter_colour(img, (lx, ly, z), est, SIGMA, 0.0, -0.5)
                total += 1
                right += r.colour == colour
                confidences.append(r.confidence)
    rate = right / total
    print(
        f"\nletter colour: {right}/{total} right ({rate:.1%}); "
        f"confidence mean {np.mean(confidences):.2f}, min {np.min(confidences):.2f}"
    )
    assert rate >= 0.95


def test_no_letter_no_colour(renderer, satd, doors):
    desk = satd.furniture["dieter-desk"]  # a brown desk: saturated, but no letter colour
    x, y = desk.pose[:2]
    ax, ay, ath = desk.approach_pose(satd.approach_distance)
    for light in (0.7, 1.3):
        img = renderer.render(CameraView(ax, ay, ath, 0.0, -0.5), doors, [], [], light=light)
        r = check_letter_colour(img, (x, y, desk.size[2]), (ax, ay, ath), SIGMA, 0.0, -0.5)
        assert r.colour is None and r.confidence == 0.0


def test_the_letter_expected_is_told_from_its_neighbours(renderer, satd, doors):
    desk = satd.furniture["hanno-desk"]
    x, y = desk.pose[:2]
    z = desk.size[2]
    ax, ay, ath = desk.approach_pose(satd.approach_distance)
    view = CameraView(ax - 0.4 * math.cos(ath), ay - 0.4 * math.sin(ath), ath, 0.0, -0.45)
    ys = [y - 0.48 + 0.32 * i for i in range(4)]
    items = [ItemView(f"l{i}", "letter", c, x, yy, z) for i, (c, yy) in enumerate(zip(COLOURS, ys))]
    img = renderer.render(view, doors, items, [], light=1.0)
    for c, yy in zip(COLOURS, ys):
        r = check_letter_colour(
            img, (x, yy, z), (view.x, view.y, view.heading), (0.03, 0.03, 0.01), 0.0, -0.45
        )
        assert r.colour == c and r.confidence > 0.8, r


def test_a_grey_image_is_refused(renderer, satd, doors):
    img = renderer.render(CameraView(13.8, 17.0, math.pi), doors, [], [], colour=False)
    with pytest.raises(ValueError, match="colour"):
        check_letter_colour(img, (13.2, 17.0, 0.75), (13.8, 17.0, math.pi))


def _front_of(desk, lateral: float = 0.0) -> tuple[float, float]:
    """Where people put an item on a desk (as the world does): the middle of its front part."""
    cx, cy, th = desk.pose
    fwd = desk.size[1] / 2 - 0.15
    return cx + fwd * math.cos(th) - lateral * math.sin(th), cy + fwd * math.sin(th) + lateral * math.cos(th)


def test_letters_on_a_desk_are_found_wherever_they_lie(renderer, satd, doors):
    """The robot does not know where on the desk the letter lies: every desk, one to three
    letters side by side, the owner sitting behind, lights 0.7..1.3, the estimate off by σ."""
    from modules.recipe.tasks.letter import letters_on_desk
    from world.camera import PersonView
    from world.people import seat_for

    rng = np.random.default_rng(3)
    right = total = 0
    owners = {p.desk: p.name for p in satd.people.values()}
    for desk in (f for f in satd.furniture.values() if f.category in ("desk", "table")):
        ax, ay, ath = desk.approach_pose(satd.approach_distance)
        people = (
            [PersonView(owners[desk.name], *seat_for(satd, desk.name, set()))] if desk.name in owners else []
        )
        for n in (1, 2, 3):
            colours = list(rng.choice(COLOURS, n, replace=False))
            items = [
                ItemView(f"l{i}", "letter", c, *_front_of(desk, (i - (n - 1) / 2) * 0.25), desk.size[2])
                for i, c in enumerate(colours)
            ]
            true = (ax + rng.normal(0, 0.05), ay + rng.normal(0, 0.05), ath + rng.normal(0, 0.03))
            est = tuple(np.array(true) + rng.normal(0.0, 1.0, 3) * SIGMA)
            img = renderer.render(
                CameraView(*true, 0.0, -0.5), doors, items, people, light=float(rng.uniform(0.7, 1.3))
            )
            seen = letters_on_desk(img, desk, est, SIGMA, 0.0, -0.5)
            total += 1
            right += seen.colours == sorted(colours)
    print(f"\nletters on desks: {right}/{total} sets of colours right")
    assert right / total >= 0.9


def test_an_empty_desk_shows_no_letters(renderer, satd, doors):
    from modules.recipe.tasks.letter import letters_on_desk

    for name in ("dieter-desk", "michael-desk", "meeting-table"):  # brown, grey, plain wood
        desk = satd.furniture[name]
        pose = desk.approach_pose(satd.approach_distance)
        for light in (0.7, 1.3):
            img = renderer.render(CameraView(*pose, 0.0, -0.5), doors, [], [], light=light)
            assert letters_on_desk(img, desk, pose, SIGMA, 0.0, -0.5).letters == []


def test_the_desk_letters_operator_gives_the_verdict(renderer, satd, doors):
    from modules.recipe.operators import OpInput, Params, load

    desk = satd.furniture["jan-desk"]
    pose = desk.approach_pose(satd.approach_distance)
    img = renderer.render(
        CameraView(*pose, 0.0, -0.5),
        doors,
        [ItemView("l", "letter", "green", *_front_of(desk), desk.size[2])],
        [],
    )
    op = load("recognition")["desk_letters"]

    def run(**kw):
        return op(
            OpInput.of(img, pan=0.0, tilt=-0.5),
            Params("desk_letters", {"desk": "jan-desk", "pose": list(pose), **kw}),
        ).data

    assert run(colour="green")["verdict"] == "expected"
    assert run(colour="red")["verdict"] == "other"
    assert "verdict" not in run() and run()["colours"] == ["green"]
    with pytest.raises(ValueError, match="unknown desk"):
        run(desk="kitchen")
    with pytest.raises(ValueError, match="colour"):
        run(colour="purple")
