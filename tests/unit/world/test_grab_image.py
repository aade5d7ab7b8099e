"""World.grab_image hands the true view (pose, head, doors, items, people) to the camera renderer."""

from __future__ import annotations

import importlib.util
import math

import numpy as np
import pytest

from tests.unit.world.driving import settle

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("world.camera") is None, reason="world/camera.py not written yet"
)


def test_grab_image_sizes_and_channels(make_world):
    w = make_world("name: t\nrobot: {at: meeting-table}\n")
    img = w.grab_image()
    assert img.shape == (240, 320, 3) and img.dtype == np.uint8
    grey = w.grab_image(160, 120, colour=False)
    assert grey.shape == (120, 160)


def test_the_image_follows_the_pan_tilt_head(make_world):
    w = make_world("name: t\nrobot: {pose: [10.6, 10.6, 90]}\n")
    ahead = w.grab_image().astype(int)
    w.set_pantilt(math.radians(90), 0.0)
    settle(w, 2.0)
    aside = w.grab_image().astype(int)
    assert np.mean(np.abs(ahead - aside)) > 5.0


def test_the_camera_sees_an_item_on_the_table(make_world):
    base = "name: t\nrobot: {at: meeting-table}\n"
    with_item = base + "items:\n  - {id: r, kind: letter, color: red, at: meeting-table}\n"
    empty = make_world(base)
    full = make_world(with_item)
    empty.set_pantilt(0.0, math.radians(-30))
    full.set_pantilt(0.0, math.radians(-30))
    settle(empty, 1.0)
    settle(full, 1.0)
    a, b = empty.grab_image().astype(int), full.grab_image().astype(int)
    changed = np.abs(a - b).sum(axis=2) > 60
    assert changed.sum() > 20
