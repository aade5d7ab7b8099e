"""Recipe's services between real processes: pipelines, results by reference, bad input, events."""

from __future__ import annotations

import math
import time

import msgpack
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tcx import keys
from tcx.messages import VisualEvent
from tests.recipe.camera import SHELF_VIEW
from tests.recipe.conftest import call, ok, server_info
from tests.support import wait_until
from world.camera import CameraView, PersonView

SERVICES = [
    "grab",
    "roi",
    "process",
    "load_module",
    "unload_module",
    "watch",
    "image",
    "config",
    "restore",
    "params",
]


def pixels(bus, image: int) -> np.ndarray:
    d = ok(bus, "image", {"image": image, "data": True})
    shape = (d["height"], d["width"]) if d["channels"] == 1 else (d["height"], d["width"], 3)
    return np.frombuffer(d["data"], np.uint8).reshape(shape)


def test_roi_canny_lines_pipeline_finds_the_shelf_edges(recipe, recipe_bus):
    bus = recipe_bus
    for m in ("edges", "lines"):
        ok(bus, "load_module", {"module": m})
    grab = ok(bus, "grab", {"width": 320, "height": 240, "colour": True})
    assert (grab["width"], grab["height"], grab["channels"]) == (320, 240, 3)
    roi = ok(
        bus, "roi", {"image": grab["image"], "x": 50, "y": 10, "w": 250, "h": 220}
    )  # around the shelf (cols 70..272)
    edges = ok(bus, "process", {"roi": roi["roi"], "operator": "canny", "params": {"low": 25, "high": 70}})
    assert edges["image"] != grab["image"] and edges["roi"] != roi["roi"]
    lines = ok(bus, "process", {"roi": edges["roi"], "operator": "lines", "params": {"min_length": 60}})
    segs = np.array(lines["result"]["lines"])
    vertical = segs[np.abs(segs[:, 0] - segs[:, 2]) < 3]
    assert len(vertical) >= 2, segs  # the shelf's long vertical edges
    assert (
        segs[:, [0, 2]].min() >= 50 and segs[:, [0, 2]].max() < 300
    )  # coordinates of the frame, inside the ROI
    # the result image lives in shared memory: full frame, edges only inside the ROI
    img = pixels(bus, edges["image"])
    assert img.shape == (240, 320) and set(np.unique(img)) <= {0, 255}
    outside = img.copy()
    outside[10:230, 50:300] = 0
    assert outside.max() == 0 and img.max() == 255
    info = ok(bus, "image", {"image": edges["image"]})
    assert info["parent"] == grab["image"] and info["source"] == "ip1:canny"


def test_every_operator_module_runs_through_the_bus(recipe, recipe_bus):
    bus = recipe_bus
    for m in ("edges", "roi", "colour", "lines", "blobs", "recognition", "motion"):
        ok(bus, "load_module", {"server": "ip2", "module": m})
    a, b = ok(bus, "grab")["image"], ok(bus, "grab")["image"]

    def run(op, **kw):
        return ok(bus, "process", {"server": "ip2", "operator": op, **kw})

    assert run("sobel", image=a)["image"]
    roi = run("create_roi", image=a, params={"around": [200, 100], "size": [40, 40]})
    assert roi["result"]["roi"] == [180, 80, 40, 40] and roi["roi"]
    assert run("segment_colour", image=a, params={"colour": "red"})["result"]["pixels"] == 0
    assert run("classify_colour", image=a)["result"]["colour"] in (None, "red", "yellow", "green", "blue")
    assert run("blobs", image=run("canny", image=a)["image"], params={"min_area": 30})["result"]["blobs"]
    assert run("motion", image=b, images=[a])["result"]["regions"] == []  # a still scene
    x, y, th = SHELF_VIEW.x, SHELF_VIEW.y, SHELF_VIEW.heading
    found = run(
        "find_furniture",
        image=a,
        params={
            "furniture": "wolfram-shelf",
            "pose": [x + 0.05, y - 0.05, th + 0.03],
            "sigma": [0.1, 0.1, math.radians(3)],
        },
    )["result"]
    assert found["recognized"] and found["confidence"] > 0.7
    assert abs(found["pose"][0] - x) < 0.05 and abs(found["pose"][2] - th) < math.radians(1.5)
    unloaded = ok(bus, "unload_module", {"server": "ip2", "module": "blobs"})
    assert "blobs" not in unloaded["modules"] and "blobs" not in server_info(bus, "ip2")["modules"]
    reply = call(bus, "process", {"server": "ip2", "image": a, "operator": "blobs"})
    assert not reply.ok and "not loaded" in reply.error


@pytest.mark.parametrize(
    "service, args, words",
    [
        ("process", {"image": 10**6, "operator": "canny"}, "no image"),
        ("process", {"operator": "canny"}, "image or an roi"),
        ("process", {"image": 1, "operator": "../etc"}, "bad operator"),
        ("process", {"image": 1, "operator": "canny", "server": "ip9"}, "unknown processing server"),
        ("process", {"image": 1, "operator": "canny", "params": {"low": "x"}}, "low must be a number"),
        ("process", {"image": 1, "operator": "canny", "params": {"lo": 1}}, "unknown parameters"),
        ("load_module", {"module": "os"}, "no operator module"),
        ("load_module", {"module": "Edges!"}, "bad operator module"),
        ("roi", {"image": 1, "x": 300, "y": 0, "w": 100, "h": 10}, "does not lie inside"),
        ("grab", {"width": -3}, "positive integers"),
        ("grab", {"colour": "yes"}, "colour must be true or false"),
        ("watch", {"action": "start", "class": "thumb-detected"}, "unknown visual event class"),
        ("watch", {"action": "stop", "watch": 77}, "no watch"),
    ],
)
def test_bad_requests_get_a_clear_reason(recipe, recipe_bus, service, args, words):
    bus = recipe_bus
    ok(bus, "load_module", {"module": "edges"})
    if "image" in args and args["image"] == 1:
        args = {**args, "image": ok(bus, "grab")["image"]}
    reply = call(bus, service, args)
    assert not reply.ok and words in reply.error, reply.error


def test_watching_for_a_person_approaching_publishes_motion_events(recipe, camera, recipe_bus):
    bus = recipe_bus
    events: list[VisualEvent] = []
    bus.subscribe(keys.data("recipe", "event"), VisualEvent, lambda m, _k: events.append(m))
    hallway = CameraView(3.0, 10.6, 0.0)
    start = camera.grabs
    camera.light = None  # the camera's brightness changes from frame to frame
    camera.scene = lambda n: (
        hallway,
        [PersonView("jan", max(5.0, 14.0 - 0.5 * (n - start)), 10.9)] if n - start >= 6 else [],
    )
    try:
        w = ok(
            bus,
            "watch",
            {"action": "start", "class": "image-region-with-motion", "server": "ip1", "period": 0.1},
        )
        wait_until(lambda: len(events) >= 3, 10.0, "motion events")
        stopped = ok(bus, "watch", {"action": "stop", "watch": w["watch"]})
    finally:
        camera.scene = lambda n: (SHELF_VIEW, [])
        camera.light = 1.0
    assert stopped["frames"] >= 7 and stopped["events"] >= 3
    first = events[0]
    assert first.kind == "image-region-with-motion" and first.watch == w["watch"]
    x, y, bw, bh = first.bbox
    assert 100 < x + bw / 2 < 170 and bh > 8  # where the person is (near the image centre, slightly left)
    # no event from the still frames before the person came into view (light changed on every one)
    assert first.t >= 0.1 * (start + 6) - 1e-6


plain = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=12)
    | st.binary(max_size=16)
)
values = st.recursive(
    plain,
    lambda c: st.lists(c, max_size=3) | st.dictionaries(st.text(max_size=6), c, max_size=3),
    max_leaves=10,
)
arg_names = [
    "image",
    "roi",
    "operator",
    "params",
    "server",
    "module",
    "images",
    "timeout",
    "x",
    "y",
    "w",
    "h",
    "width",
    "height",
    "colour",
    "camera",
    "action",
    "class",
    "watch",
    "period",
    "data",
    "op",
    "frame",
    "extras",
    "output",
    "meta",
    "set",
    "config",
]
call_shaped = st.builds(
    lambda args: msgpack.packb({"_k": "call", "_v": 1, "args": args}, use_bin_type=True),
    st.dictionaries(
        st.sampled_from(arg_names),
        values | st.sampled_from(["canny", "ip1", "edges", "start", "process", "load"]),
        max_size=5,
    ),
)
garbage = (
    st.binary(max_size=200) | st.builds(lambda v: msgpack.packb(v, use_bin_type=True), values) | call_shaped
)
targets = st.sampled_from(
    [keys.srv("recipe", s) for s in SERVICES]
    + [keys.srv("recipe_ip1", "control"), keys.srv("recipe_ip2", "control")]
)


RECIPE_MODULES = ["recipe", "recipe_ip1", "recipe_ip2"]  # the capture server and its processing servers


def assert_recipe_alive_and_answering(recipe, bus) -> None:
    """The capture server's process runs, it and its processing servers keep their liveliness
    tokens and answer a service call, and the capture server sees both servers up, never
    restarted (their heartbeats come)."""
    assert recipe.poll() is None, "the capture server died"
    alive = set(bus.alive_modules(1.0))
    assert set(RECIPE_MODULES) <= alive, f"no liveliness token: {sorted(set(RECIPE_MODULES) - alive)}"
    for name in RECIPE_MODULES:
        reply = bus.call(keys.srv(name, "params"), {}, timeout=5.0)
        assert reply.ok, (name, reply.error)
    servers = ok(bus, "config")["servers"]
    for s in ("ip1", "ip2"):
        assert servers[s]["state"] == "up" and servers[s]["restarts"] == 0, servers[s]


def test_garbage_on_every_service(recipe, recipe_bus):
    sent: list[str] = []

    @settings(max_examples=250, deadline=None)
    @given(payload=garbage, key=targets)
    def send(payload, key):
        list(recipe_bus.session.get(key, payload=payload, timeout=0.5))
        sent.append(key)

    send()
    assert sent, "no garbage was sent"
    assert_recipe_alive_and_answering(recipe, recipe_bus)


def test_garbage_killed_nothing(recipe, recipe_bus):
    bus = recipe_bus
    for w in ok(bus, "watch", {"action": "list"})["watches"]:
        ok(bus, "watch", {"action": "stop", "watch": w["watch"]})
    cfg = ok(bus, "config")
    assert recipe.poll() is None
    for s in ("ip1", "ip2"):
        assert cfg["servers"][s]["state"] == "up", cfg["servers"][s]
        assert cfg["servers"][s]["restarts"] == 0, cfg["servers"][s]
    ok(bus, "load_module", {"module": "edges"})
    assert ok(bus, "process", {"image": ok(bus, "grab")["image"], "operator": "canny"})["done"]
    time.sleep(1.2)
    assert call(bus, "config").ok


def test_parameters_are_checked_at_run_time(recipe, recipe_bus):
    bus = recipe_bus
    assert bus.call(keys.srv("recipe", "params"), {"set": {"hang_timeout": 2.5}}).ok
    for bad in ({"hang_timeout": "soon"}, {"slots": 64}, {"servers": ["x"]}):
        reply = bus.call(keys.srv("recipe", "params"), {"set": bad})
        assert not reply.ok, bad
    params = bus.call(keys.srv("recipe", "params"), {}).data
    assert params["hang_timeout"] == 2.5 and params["slots"] == 32 and params["servers"] == ["ip1", "ip2"]
    reply = bus.call(keys.srv("recipe_ip1", "params"), {"set": {"parent": 1}})
    assert not reply.ok and "fixed" in reply.error
    assert bus.call(keys.srv("recipe_ip1", "params"), {}).data["parent"] != 1
