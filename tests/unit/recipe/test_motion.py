"""Watching for a person approaching: motion events from frame differencing."""

from __future__ import annotations

import numpy as np
import pytest

from modules.recipe.operators.motion import detect_motion
from modules.recipe.tasks.camera import CameraModel
from modules.recipe.tasks.motion import MOTION_EVENT, watch_for_motion
from world.camera import CameraView, PersonView

VIEW = CameraView(3.0, 10.6, 0.0)  # west end of the hallway, looking east


def test_a_still_scene_under_changing_light_has_no_events(renderer, doors):
    frames = [
        (0.5 * i, renderer.render(VIEW, doors, [], [], colour=False)) for i in range(10)
    ]  # light drawn per frame
    assert watch_for_motion(frames) == []


def test_a_person_approaching_is_seen_where_they_are(renderer, doors):
    def person(i: int) -> list[PersonView]:
        return [PersonView("jan", 14.0 - 0.6 * (i - 3), 10.9)] if i >= 3 else []

    frames = [(0.5 * i, renderer.render(VIEW, doors, [], person(i), colour=False)) for i in range(12)]
    events = watch_for_motion(frames)
    assert events and all(e["class"] == MOTION_EVENT for e in events)
    assert min(e["image"] for e in events) == 3  # nothing before the person appeared
    cam = CameraModel()
    seen = {e["image"] for e in events}
    assert set(range(3, 12)) <= seen  # every frame with the person in it
    for i in (6, 8, 11):
        px = 14.0 - 0.6 * (i - 3)
        ((u, v),) = cam.project((VIEW.x, VIEW.y, VIEW.heading), 0.0, 0.0, np.array([[px, 10.9, 1.0]]))[0]
        boxes = [e["bbox"] for e in events if e["image"] == i]
        assert any(x - 4 <= u <= x + w + 4 for x, y, w, h in boxes), (
            f"frame {i}: person at column {u:.0f}, boxes {boxes}"
        )
    sizes = [max(e["bbox"][3] for e in events if e["image"] == i) for i in (6, 11)]
    assert sizes[1] > 1.3 * sizes[0]  # coming closer: from 10.8 m to 6.2 m


def test_frames_of_different_sizes_are_refused(renderer, doors):
    a = renderer.render(VIEW, doors, [], [], colour=False)
    b = renderer.render(VIEW, doors, [], [], size=(120, 160), colour=False)
    with pytest.raises(ValueError, match="differ in size"):
        detect_motion(a, b)
