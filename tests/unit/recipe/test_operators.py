"""Operator modules called directly: results, in-place output, parameter checks, loading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from modules.recipe import operators
from modules.recipe.operators import OpInput, Params
from modules.recipe.operators.colour import classify_colour, colour_mask
from modules.recipe.operators.lines import support
from world.camera import CameraView, ItemView

SHELF = CameraView(9.6, 16.2, math.atan2(0.8, 2.53))


@pytest.fixture(scope="module")
def frame(renderer, doors) -> np.ndarray:
    return renderer.render(SHELF, doors, [], [], light=1.0)


def run(module: str, op: str, inp: OpInput, **params):
    return operators.load(module)[op](inp, Params(op, params))


def canvas_input(frame: np.ndarray, roi=None):
    """An input whose result canvas is a known array, as a processing server's slot would be."""
    full = {}

    def canvas(channels: int) -> np.ndarray:
        full["c"] = np.full(frame.shape[:2] if channels == 1 else frame.shape, 7, np.uint8)
        full["c"].fill(0)
        return full["c"]

    inp = OpInput.of(frame, roi)
    inp.canvas = canvas
    return inp, full


def test_canny_and_sobel_write_their_result_in_place(frame):
    for op, module in (("canny", "edges"), ("sobel", "edges"), ("segment_colour", "colour")):
        inp, full = canvas_input(frame, (50, 10, 250, 220))
        res = run(module, op, inp)
        assert np.shares_memory(res.image, full["c"]), op  # no copy of the result
        assert res.image.shape == (220, 250)
        outside = full["c"].copy()
        outside[10:230, 50:300] = 0
        assert outside.max() == 0


def test_hough_and_lsd_find_the_shelf_verticals(frame):
    for method in ("hough", "lsd"):
        res = run("lines", "lines", OpInput.of(frame, (50, 10, 250, 220)), method=method, min_length=60)
        segs = np.array(res.data["lines"])
        xs = sorted({round((s[0] + s[2]) / 2) for s in segs if abs(s[0] - s[2]) < 3})
        assert xs and xs[0] < 80 and xs[-1] > 260, (method, segs)  # both long vertical edges (cols ~70, ~272)


def test_match_lines_reports_coverage_of_predicted_lines(frame):
    predicted = [[70.0, 60.0, 70.0, 190.0], [272.0, 40.0, 272.0, 230.0], [150.0, 60.0, 150.0, 190.0]]
    res = run("lines", "match_lines", OpInput.of(frame), predicted=predicted, max_distance=3)
    cover = [m["coverage"] for m in res.data["matches"]]
    assert cover[0] > 0.8 and cover[1] > 0.8 and cover[2] == 0.0  # nothing at column 150: the shelf's face
    assert 0.5 < res.data["confidence"] < 0.75


def test_support_gives_a_segment_to_one_predicted_line_only():
    predicted = np.array([[10.0, 0, 10, 100], [12.0, 0, 12, 100]])
    detected = np.array([[11.8, 0, 11.8, 100]])
    cover, who = support(predicted, detected, 3.0)
    assert who == [[], [0]] and list(cover) == [0.0, 1.0]


def test_colour_segmentation_and_classification(renderer, satd, doors):
    desk = satd.furniture["hanno-desk"]
    x, y = desk.pose[:2]
    ax, ay, ath = desk.approach_pose(satd.approach_distance)
    view = CameraView(ax, ay, ath, 0.0, -0.5)
    for colour in ("red", "yellow", "green", "blue"):
        img = renderer.render(
            view, doors, [ItemView("l", "letter", colour, x, y, desk.size[2])], [], light=0.7
        )
        assert colour_mask(img, colour).any()
        v = classify_colour(img[60:200, 80:240])
        assert v.colour == colour and v.confidence > 0.95
    plain = renderer.render(view, doors, [], [], light=1.3)
    assert classify_colour(plain).colour is None  # desk, wall, floor: no letter colour


def test_blobs_motion_roi(frame, renderer, doors):
    mask = np.zeros((240, 320), np.uint8)
    mask[10:30, 10:50] = 255
    mask[100:103, 200:202] = 255
    blobs = run("blobs", "blobs", OpInput.of(mask), min_area=20).data["blobs"]
    assert blobs == [{"bbox": [10, 10, 40, 20], "area": 800, "centroid": [29.5, 19.5]}]
    still = renderer.render(SHELF, doors, [], [], light=0.8)
    inp = OpInput.of(frame)
    inp.extras = [still]
    assert run("motion", "motion", inp).data["regions"] == []
    roi = run("roi", "create_roi", OpInput.of(frame), rect=[300, 200, 100, 100]).roi
    assert roi == (300, 200, 20, 40)  # clipped to the frame
    assert run("roi", "bounding_roi", OpInput.of(mask)).roi == (10, 10, 192, 93)


@pytest.mark.parametrize(
    "module, op, params, words",
    [
        ("edges", "canny", {"low": 300, "high": 100}, "low must not exceed high"),
        ("edges", "canny", {"low": "a"}, "low must be a number"),
        ("edges", "canny", {"sigma": 1}, "unknown parameters"),
        ("edges", "sobel", {"ksize": 4}, "odd"),
        ("colour", "segment_colour", {"colour": "mauve"}, "colour must be one of"),
        ("lines", "match_lines", {"predicted": [[1, 2, 3]]}, "each segment"),
        ("roi", "create_roi", {"rect": [500, 500, 10, 10]}, "outside"),
        ("motion", "motion", {}, "reference frame"),
    ],
)
def test_bad_parameters_are_a_clear_error(frame, module, op, params, words):
    with pytest.raises(ValueError, match=words):
        run(module, op, OpInput.of(frame), **params)


def test_loading_operator_modules_by_name():
    assert set(operators.load("edges")) == {"canny", "sobel"}
    for bad, words in (
        ("os", "no operator module"),
        ("../x", "bad operator module"),
        ("Edges", "bad operator module"),
        ("__init__", "bad operator module"),
    ):
        with pytest.raises(ValueError, match=words):
            operators.load(bad)


def test_result_data_is_made_plain_for_the_bus():
    from modules.recipe.operators import plain

    assert plain({"a": np.int64(3), "b": np.array([[1.5, 2.0]]), "c": (np.float32(0.5), None)}) == {
        "a": 3,
        "b": [[1.5, 2.0]],
        "c": [0.5, None],
    }
    with pytest.raises(ValueError, match="cannot travel"):
        plain({"x": object()}, "blobs")
