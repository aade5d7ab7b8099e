"""The camera renderer: images of the A-wing that the recipe operators can work on."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import yaml

from maps.b21 import CAMERA_FOV, CAMERA_HEIGHT
from maps.satd import MAP_DIR, SatdMap
from world.camera import CameraRenderer, CameraView, ItemView, PersonView

H, W = 240, 320
F = (W / 2) / math.tan(CAMERA_FOV / 2)  # pinhole focal length in pixels (square pixels)


@pytest.fixture(scope="module")
def satd() -> SatdMap:
    return SatdMap.load("a-wing")


@pytest.fixture(scope="module")
def renderer(satd: SatdMap) -> CameraRenderer:
    return CameraRenderer(satd, seed=3)


def all_open(satd: SatdMap) -> dict[str, float]:
    return {name: math.pi / 2 for name in satd.doors}


def project(view: CameraView, x: float, y: float, z: float) -> tuple[float, float]:
    """(row, col) of a world point in an H x W image: an independent pinhole model."""
    yaw = view.heading + view.pan
    dx, dy = x - view.x, y - view.y
    fwd = dx * math.cos(yaw) + dy * math.sin(yaw)
    lat = -dx * math.sin(yaw) + dy * math.cos(yaw)
    dz = z - CAMERA_HEIGHT
    ct, st = math.cos(view.tilt), math.sin(view.tilt)
    depth = fwd * ct + dz * st
    up = dz * ct - fwd * st
    return H / 2 - F * up / depth, W / 2 - F * lat / fwd


def facing(x: float, y: float, tx: float, ty: float, tilt: float = 0.0) -> CameraView:
    return CameraView(x, y, math.atan2(ty - y, tx - x), 0.0, tilt)


# ------------------------------------------------------------------ basic properties


def test_shape_dtype_colour_and_grey(renderer: CameraRenderer, satd: SatdMap) -> None:
    view = CameraView(3.0, 10.6, 0.0)
    img = renderer.render(view, all_open(satd), [], [])
    assert img.shape == (H, W, 3) and img.dtype == np.uint8
    grey = renderer.render(view, all_open(satd), [], [], colour=False)
    assert grey.shape == (H, W) and grey.dtype == np.uint8
    small = renderer.render(view, all_open(satd), [], [], size=(60, 80), colour=False)
    assert small.shape == (60, 80)
    # the grey image is the luminance of the colour one (same light, up to noise)
    c = renderer.render(view, all_open(satd), [], [], light=1.0)
    g = renderer.render(view, all_open(satd), [], [], colour=False, light=1.0)
    assert np.abs(cv2.cvtColor(c, cv2.COLOR_BGR2GRAY).astype(int) - g).mean() < 5


def test_not_constant_and_noisy(renderer: CameraRenderer, satd: SatdMap) -> None:
    # even a view of a bare wall at close range is not constant: sensor noise
    wall = CameraView(15.0, 12.6, math.pi / 2)
    img = renderer.render(wall, all_open(satd), [], [], light=1.0).astype(int)
    centre = img[100:140, 140:180]
    assert 1.5 < centre.std() < 6.0
    again = renderer.render(wall, all_open(satd), [], [], light=1.0).astype(int)
    assert not np.array_equal(img, again)
    assert np.abs(img - again).mean() < 6  # same scene, fresh noise


def test_different_poses_give_different_images(renderer: CameraRenderer, satd: SatdMap) -> None:
    a = renderer.render(CameraView(3.0, 10.6, 0.0), all_open(satd), [], [], light=1.0).astype(int)
    b = renderer.render(CameraView(3.0, 10.6, math.pi / 2), all_open(satd), [], [], light=1.0).astype(int)
    c = renderer.render(CameraView(10.6, 13.2, 1.14), all_open(satd), [], [], light=1.0).astype(int)
    assert np.abs(a - b).mean() > 10
    assert np.abs(a - c).mean() > 10
    # pan turns the view like the heading does
    d = renderer.render(
        CameraView(3.0, 10.6, 0.0, pan=math.pi / 2), all_open(satd), [], [], light=1.0
    ).astype(int)
    assert np.abs(b - d).mean() < 6


def test_hallway_structure(renderer: CameraRenderer, satd: SatdMap) -> None:
    # looking down the hallway: ceiling above, floor (grey-blue) below, walls in between
    img = renderer.render(CameraView(3.0, 10.6, 0.0), all_open(satd), [], [], light=1.0).astype(int)
    floor = img[-10:, 140:180].reshape(-1, 3).mean(axis=0)
    ceiling = img[:10, 140:180].reshape(-1, 3).mean(axis=0)
    assert floor[0] > floor[2] + 20  # blue over red
    assert ceiling.mean() > floor.mean() + 40


def test_light_scales_brightness(renderer: CameraRenderer, satd: SatdMap) -> None:
    view = CameraView(10.6, 13.2, 1.14)
    means = [renderer.render(view, all_open(satd), [], [], light=k).mean() for k in (0.7, 1.0, 1.3)]
    assert means[0] < means[1] < means[2]
    rand = [renderer.render(view, all_open(satd), [], []).mean() for _ in range(6)]
    assert max(rand) - min(rand) > 5  # light=None draws a brightness per frame
    assert means[0] - 10 < min(rand) and max(rand) < means[2] + 10


def test_unknown_door_is_an_error(renderer: CameraRenderer) -> None:
    with pytest.raises(ValueError, match="A-999"):
        renderer.render(CameraView(3.0, 10.6, 0.0), {"A-999": 0.0}, [], [])


# ------------------------------------------------------------------ wolfram-shelf: long vertical edges

SHELF_CAMERA = (10.6, 13.2)  # the A-111 doorway


def _vertical_lines(
    img: np.ndarray, col_lo: float, col_hi: float, min_len: float
) -> list[tuple[int, int, int, int]]:
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    edges = cv2.Canny(cv2.GaussianBlur(grey, (5, 5), 0), 30, 90)
    lines = cv2.HoughLinesP(edges, 1, np.pi / 180, threshold=40, minLineLength=int(min_len), maxLineGap=5)
    out = []
    for x1, y1, x2, y2 in [] if lines is None else lines.reshape(-1, 4):
        long = math.hypot(x2 - x1, y2 - y1) >= min_len
        vertical = abs(x2 - x1) <= math.tan(math.radians(8)) * abs(y2 - y1)
        if long and vertical and col_lo <= (x1 + x2) / 2 <= col_hi:
            out.append((int(x1), int(y1), int(x2), int(y2)))
    return out


def _shelf_region(satd: SatdMap, view: CameraView) -> tuple[float, float, float]:
    """Column range of the shelf's visible corners and its projected height at the far corner."""
    x0, y0, x1, y1 = satd.furniture["wolfram-shelf"].footprint()
    height = satd.furniture["wolfram-shelf"].size[2]
    cols, spans = [], []
    for x, y in ((x0, y0), (x1, y0), (x0, y1)):
        top, c = project(view, x, y, height)
        bottom, _ = project(view, x, y, 0.0)
        cols.append(c)
        spans.append(bottom - top)
    return min(cols), max(cols), min(spans)


def test_wolfram_shelf_has_long_vertical_edges(renderer: CameraRenderer, satd: SatdMap) -> None:
    x, y = satd.furniture["wolfram-shelf"].pose[:2]
    view = facing(*SHELF_CAMERA, x, y)
    lo, hi, span = _shelf_region(satd, view)
    assert 0 < lo < hi < W and span > 0.3 * H  # the shelf is in view and tall in the image
    for light in (0.7, 1.3):
        img = renderer.render(view, all_open(satd), [], [], light=light)
        lines = _vertical_lines(img, lo - 4, hi + 4, 0.6 * span)
        xs = sorted({round((line[0] + line[2]) / 2) for line in lines})
        assert len(lines) >= 2, f"light {light}: long vertical lines {lines}"
        assert xs[-1] - xs[0] > 0.3 * (hi - lo), (
            f"light {light}: lines only at {xs}"
        )  # both ends, not one edge


def test_without_the_shelf_the_region_has_no_long_vertical_edges(satd: SatdMap) -> None:
    with open(MAP_DIR / "a-wing.yaml", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    data["furniture"] = [f for f in data["furniture"] if f["name"] != "wolfram-shelf"]
    bare = CameraRenderer(SatdMap(data), seed=3)
    x, y = satd.furniture["wolfram-shelf"].pose[:2]
    view = facing(*SHELF_CAMERA, x, y)
    lo, hi, span = _shelf_region(satd, view)
    img = bare.render(view, all_open(satd), [], [], light=1.0)
    assert _vertical_lines(img, lo - 4, hi + 4, 0.6 * span) == []


# ------------------------------------------------------------------ coloured letters

HUE_BANDS = {"red": ((0, 8), (170, 180)), "yellow": ((20, 35),), "green": ((45, 85),), "blue": ((100, 130),)}


def _classify(pixels_bgr: np.ndarray) -> dict[str, float]:
    hsv = cv2.cvtColor(pixels_bgr.reshape(-1, 1, 3), cv2.COLOR_BGR2HSV).reshape(-1, 3).astype(int)
    hue, sat, val = hsv[:, 0], hsv[:, 1], hsv[:, 2]
    vivid = (sat > 100) & (val > 60)
    return {
        name: float(np.mean(vivid & np.any([(hue >= a) & (hue <= b) for a, b in bands], axis=0)))
        for name, bands in HUE_BANDS.items()
    }


def _item_region(view: CameraView, x: float, y: float, z: float, sx: float, sy: float) -> tuple[slice, slice]:
    """The inner part of the projected top of an item of extent sx x sy at (x, y, z)."""
    pts = [project(view, x + ex * sx / 2, y + ey * sy / 2, z) for ex in (-1, 1) for ey in (-1, 1)]
    rows, cols = [p[0] for p in pts], [p[1] for p in pts]
    rc, cc = project(view, x, y, z)
    shrink = 0.5
    r0, r1 = rc + shrink * (min(rows) - rc), rc + shrink * (max(rows) - rc)
    c0, c1 = cc + shrink * (min(cols) - cc), cc + shrink * (max(cols) - cc)
    rs = slice(int(math.ceil(r0)), max(int(math.floor(r1)), int(math.ceil(r0)) + 1))
    cs = slice(int(math.ceil(c0)), max(int(math.floor(c1)), int(math.ceil(c0)) + 1))
    return rs, cs


@pytest.mark.parametrize("name", ["red", "yellow", "green", "blue"])
@pytest.mark.parametrize("where", ["approach-tilted", "back-level"])
def test_letter_on_desk_has_its_colour(
    renderer: CameraRenderer, satd: SatdMap, name: str, where: str
) -> None:
    desk = satd.furniture["hanno-desk"]
    x, y = desk.pose[:2]
    z = desk.size[2]
    ax, ay, ath = desk.approach_pose(satd.approach_distance)
    if where == "approach-tilted":
        view = CameraView(ax, ay, ath, 0.0, -0.5)
    else:  # 1 m further back, camera level: the letter is small and seen at a grazing angle
        view = CameraView(ax - math.cos(ath), ay - math.sin(ath), ath, 0.0, 0.0)
    letter = ItemView("letter-1", "letter", name, x, y, z)
    rs, cs = _item_region(view, x, y, z, 0.30, 0.22)
    assert 0 <= rs.start < rs.stop <= H and 0 <= cs.start < cs.stop <= W
    assert (rs.stop - rs.start) * (cs.stop - cs.start) >= 6
    for light in (0.7, 0.85, 1.0, 1.15, 1.3):
        img = renderer.render(view, all_open(satd), [letter], [], light=light)
        share = _classify(img[rs, cs])
        assert share[name] > 0.9, f"{name} letter at light {light}: {share}"
        assert all(v < 0.05 for k, v in share.items() if k != name), f"{name} at light {light}: {share}"
        # and the colour belongs to the letter: without it, the desk there is not that colour
        plain = renderer.render(view, all_open(satd), [], [], light=light)
        assert _classify(plain[rs, cs])[name] < 0.05


def test_four_letters_side_by_side_are_segmented_by_colour(renderer: CameraRenderer, satd: SatdMap) -> None:
    desk = satd.furniture["hanno-desk"]
    x, y = desk.pose[:2]
    z = desk.size[2]
    ax, ay, ath = desk.approach_pose(satd.approach_distance)
    view = CameraView(ax - 0.4 * math.cos(ath), ay - 0.4 * math.sin(ath), ath, 0.0, -0.45)
    colours = ["red", "yellow", "green", "blue"]
    ys = [y - 0.48 + 0.32 * i for i in range(4)]  # the desk runs along y; it faces east
    items = [ItemView(f"l{i}", "letter", c, x, yy, z) for i, (c, yy) in enumerate(zip(colours, ys))]
    for light in (0.7, 1.3):
        img = renderer.render(view, all_open(satd), items, [], light=light)
        for c, yy in zip(colours, ys):
            rs, cs = _item_region(view, x, yy, z, 0.30, 0.22)
            share = _classify(img[rs, cs])
            assert max(share, key=share.get) == c and share[c] > 0.9, f"{c} at light {light}: {share}"


# ------------------------------------------------------------------ doors and people


def test_open_and_closed_door_differ_in_the_door_region(renderer: CameraRenderer, satd: SatdMap) -> None:
    door = satd.doors["A-120"]
    view = CameraView(door.centre[0], door.centre[1] + 1.8, -math.pi / 2)
    face_y = door.doorway.y1  # the hallway face of the wall
    _, c_west = project(view, door.doorway.x0, face_y, 0.0)
    _, c_east = project(view, door.doorway.x1, face_y, 0.0)
    top, _ = project(view, door.centre[0], face_y, 1.9)
    bottom, _ = project(view, door.centre[0], face_y, 0.1)
    lo, hi = sorted((c_west, c_east))
    rs, cs = slice(max(int(top), 0), min(int(bottom), H)), slice(int(lo) + 3, int(hi) - 3)
    assert cs.stop - cs.start > 50 and rs.stop - rs.start > 50
    doors = all_open(satd)
    opened = renderer.render(view, doors, [], [], light=1.0).astype(int)
    closed = renderer.render(view, {**doors, "A-120": 0.0}, [], [], light=1.0).astype(int)
    ajar = renderer.render(view, {**doors, "A-120": math.radians(35)}, [], [], light=1.0).astype(int)
    assert np.abs(opened[rs, cs] - closed[rs, cs]).mean() > 30
    assert np.abs(ajar[rs, cs] - closed[rs, cs]).mean() > 10
    # outside the doorway (the hallway wall to the east) nothing changes but the noise
    side = (slice(40, 200), slice(0, max(int(lo) - 8, 5)))
    assert np.abs(opened[side] - closed[side]).mean() < 6
    # the closed leaf is wood: red over green over blue
    b, g, r = closed[rs, cs].reshape(-1, 3).mean(axis=0)
    assert r > g + 20 > b + 40


def test_person_occludes_what_is_behind(renderer: CameraRenderer, satd: SatdMap) -> None:
    view = CameraView(5.0, 10.6, 0.0)
    alone = renderer.render(view, all_open(satd), [], [], light=1.0).astype(int)
    person = PersonView("jan", 9.0, 10.6)
    seen = renderer.render(view, all_open(satd), [], [person], light=1.0).astype(int)
    head, c = project(view, 9.0 - 0.22, 10.6, 1.6)
    legs, _ = project(view, 9.0 - 0.22, 10.6, 0.3)
    body = (slice(int(head), int(legs)), slice(int(c) - 5, int(c) + 5))
    assert np.abs(seen[body] - alone[body]).mean() > 20
    feet, _ = project(view, 9.0 - 0.22, 10.6, 0.0)
    assert feet < H and head > 0
    above, _ = project(view, 9.0 - 0.22, 10.6, 1.9)
    clear = (slice(0, int(above) - 2), slice(int(c) - 5, int(c) + 5))
    assert np.abs(seen[clear] - alone[clear]).mean() < 6  # 1.7 m tall: the wall shows above
