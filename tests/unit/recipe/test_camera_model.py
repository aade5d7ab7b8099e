"""The vision tasks' camera model projects where `world.camera` draws."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from modules.recipe.tasks.camera import CameraModel
from world.camera import CameraView

CAM = CameraModel()


def edge_columns(img: np.ndarray, row: int) -> np.ndarray:
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY).astype(float)
    grad = np.abs(np.diff(grey[row - 3 : row + 4].mean(axis=0)))
    return np.flatnonzero(grad > 40) + 0.5  # between pixel c and c + 1


@pytest.mark.parametrize("x, y, tilt", [(9.6, 16.2, 0.0), (10.0, 15.0, 0.12), (9.3, 18.6, -0.08)])
def test_shelf_corners_project_onto_the_rendered_outline(renderer, satd, doors, x, y, tilt):
    x0, y0, x1, y1 = satd.furniture["wolfram-shelf"].footprint()
    heading = math.atan2(17.0 - y, x0 - x)
    img = renderer.render(CameraView(x, y, heading, 0.0, tilt), doors, [], [], light=1.0)
    outline = [(x0, y0), (x0, y1)] + ([(x1, y0)] if y < y0 else []) + ([(x1, y1)] if y > y1 else [])
    silhouette = [
        min(outline, key=lambda c: math.atan2(c[1] - y, c[0] - x)),
        max(outline, key=lambda c: math.atan2(c[1] - y, c[0] - x)),
    ]
    for cx, cy in silhouette:
        uv, ok = CAM.project((x, y, heading), 0.0, tilt, np.array([[cx, cy, 1.25]]))
        ((u, v),) = uv
        assert ok[0]
        cols = edge_columns(img, int(round(v)))
        assert np.min(np.abs(cols - u)) <= 1.0, f"corner {cx, cy} at column {u:.1f}; edges at {cols}"
    # the top edge: the row where the dark shelf starts under the light wall
    ((u, v),) = CAM.project((x, y, heading), 0.0, tilt, np.array([[x0, 17.0, 2.0]]))[0]
    column = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)[:, int(round(u))].astype(float)
    step = np.flatnonzero(np.abs(np.diff(column)) > 40) + 0.5
    assert np.min(np.abs(step - v)) <= 1.0, f"top edge at row {v:.1f}; steps at {step}"


def test_points_behind_the_camera_do_not_project():
    uv, ok = CAM.project(
        (0.0, 0.0, 0.0), 0.0, 0.0, np.array([[-1.0, 0.0, 1.25], [2.0, 0.0, 1.25], [0.01, 0.0, 1.25]])
    )
    assert list(ok) == [False, True, False]
    assert uv[1] == pytest.approx([CAM.width / 2 - 0.5, CAM.height / 2 - 0.5])


def test_pan_turns_the_view_like_the_heading():
    pts = np.array([[3.0, 1.0, 0.5], [4.0, -0.5, 2.0]])
    a, _ = CAM.project((1.0, 2.0, 0.3), 0.2, 0.1, pts)
    b, _ = CAM.project((1.0, 2.0, 0.5), 0.0, 0.1, pts)
    assert np.allclose(a, b)
