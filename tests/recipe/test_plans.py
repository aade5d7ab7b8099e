"""Image processing as plans, against real processes: the SRC's Recipe process modules (the bus
binding) drive the capture server and its processing servers; the plans are the book's.

The interpreter runs on wall time in the test process, as in the src_agent; camera and head are
the stand-in of `tests.recipe.camera` (frames rendered by `world.camera.CameraRenderer`).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time

import numpy as np
import pytest

from src_agent.binding.vision import vision_process_modules
from src_agent.plans.loading import load_item
from src_agent.rpl import (
    Interpreter,
    RealtimeClock,
    SimulatedProcessModule,
    Task,
    TaskStatus,
    format_plan,
    pm_call,
    ref,
    seq,
    wait_for,
    with_failure_handler,
    with_local_fluents,
)
from src_agent.vision.plans import (
    check_letter,
    grab,
    load_modules,
    look_for_predicted_line,
    process,
    recognize_furniture,
    run_ip_example,
    watch_for_approach,
)
from tests.recipe.camera import SATD, SHELF_VIEW
from tests.recipe.conftest import ok, server_info
from tests.support import terminate, wait_until
from world.camera import CameraView, ItemView, PersonView


def controller(bus, pose=(SHELF_VIEW.x, SHELF_VIEW.y, SHELF_VIEW.heading)) -> Interpreter:
    ip = Interpreter(RealtimeClock())
    for name, value in zip(("ROBOT-X", "ROBOT-Y", "ROBOT-O"), pose):
        ip.fluent(name, value)
    for pm in vision_process_modules(bus):
        ip.register_process_module(pm)
    return ip


def run(ip: Interpreter, plan, timeout: float = 30.0) -> Task:
    """Run a plan on the interpreter's own thread, as the src_agent does."""
    out: list[Task] = []
    thread = threading.Thread(target=lambda: out.append(ip.run_until_complete(plan, timeout=timeout)))
    thread.start()
    thread.join(timeout + 5)
    assert out, "the interpreter did not return"
    return out[0]


@pytest.fixture
def camera_at(camera):
    """Point the stand-in's scene at a view (and items); restored afterwards."""

    def put(view: CameraView, items=(), people=lambda n: []):
        camera.scene = lambda n: (view, people(n))
        camera.items = list(items)

    yield put
    camera.scene, camera.items, camera.head, camera.light = (lambda n: (SHELF_VIEW, [])), [], None, 1.0


def test_ip_example_runs_as_a_plan_on_recipe(recipe, recipe_bus, camera_at):
    camera_at(SHELF_VIEW)
    ip = controller(recipe_bus)
    img_out = ip.fluent("img-out", False)
    task = run(ip, run_ip_example())
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert "(:order CREATE-ROI PROCESS-IMAGE)" in format_plan(task.node)
    info = ok(recipe_bus, "image", {"image": img_out.value, "data": True})
    assert info["source"] == "ip1:canny" and info["channels"] == 1
    edges = np.frombuffer(info["data"], np.uint8).reshape(240, 320)
    inside = edges[10:240, 100:240]
    assert inside.max() == 255 and np.count_nonzero(inside) > 50  # edges of the shelf, :THRESHOLD 80
    outside = edges.copy()
    outside[10:240, 100:240] = 0
    assert outside.max() == 0  # the borders ((100 10) (240 240)) of CREATE-ROI


def test_find_a_predicted_line_of_the_shelf(recipe, recipe_bus, camera_at):
    camera_at(SHELF_VIEW)
    ip = controller(recipe_bus, (SHELF_VIEW.x + 0.04, SHELF_VIEW.y - 0.03, SHELF_VIEW.heading + 0.02))
    t0 = time.monotonic()
    task = run(ip, look_for_predicted_line("wolfram-shelf"))
    took = time.monotonic() - t0
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert took < 5.0  # a detector was confident before the time bound


def test_a_line_that_is_not_where_predicted_fails_within_the_time_bound(recipe, recipe_bus, camera_at):
    camera_at(CameraView(9.6, 16.2, SHELF_VIEW.heading + 0.35))  # the camera looks elsewhere than believed
    ip = controller(recipe_bus)
    t0 = time.monotonic()
    task = run(ip, look_for_predicted_line("wolfram-shelf", time_bound=3.0))
    took = time.monotonic() - t0
    assert task.status is TaskStatus.FAILED
    assert task.failure.keyword == ":predicted-line-not-found", task.failure
    assert 3.0 <= took < 6.0
    assert ip.valves["WHEELS"].holder.value is None and ip.valves["CAMERA"].holder.value is None


def test_recognizing_the_shelf_corrects_the_pose_estimate(recipe, recipe_bus, camera_at):
    camera_at(SHELF_VIEW)
    error = (0.07, -0.05, math.radians(2.0))
    ip = controller(recipe_bus, tuple(np.add((SHELF_VIEW.x, SHELF_VIEW.y, SHELF_VIEW.heading), error)))
    correction, confidence = ip.fluent("SHELF-CORRECTION", None), ip.fluent("SHELF-CONFIDENCE", None)
    task = run(ip, recognize_furniture("wolfram-shelf", "SHELF-CORRECTION", "SHELF-CONFIDENCE"))
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert confidence.value > 0.7
    dx, dy, dth = correction.value
    assert math.hypot(dx + error[0], dy + error[1]) < 0.04 and abs(dth + error[2]) < math.radians(1.0)


def test_no_shelf_where_the_estimate_puts_it(recipe, recipe_bus, camera_at):
    camera_at(CameraView(3.0, 10.6, 0.0))  # in the hallway, believing to be in A-111
    ip = controller(recipe_bus)
    for name in ("SHELF-CORRECTION", "SHELF-CONFIDENCE"):
        ip.fluent(name, None)
    task = run(ip, recognize_furniture("wolfram-shelf", "SHELF-CORRECTION", "SHELF-CONFIDENCE"))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":furniture-not-recognized"


def _at_desk(desk: str, colour: str) -> tuple[CameraView, ItemView]:
    f = SATD.furniture[desk]
    ax, ay, ath = f.approach_pose(SATD.approach_distance)
    cx, cy, th = f.pose
    fwd = f.size[1] / 2 - 0.15
    return CameraView(ax, ay, ath), ItemView(
        "letter", "letter", colour, cx + fwd * math.cos(th), cy + fwd * math.sin(th), f.size[2]
    )


@pytest.mark.parametrize("wanted, verdict", [("red", "expected"), ("blue", "other")])
def test_the_letter_on_a_desk_is_looked_at(recipe, recipe_bus, camera_at, wanted, verdict):
    view, letter = _at_desk("michael-desk", "red")
    camera_at(view, [letter])
    ip = controller(recipe_bus, (view.x + 0.05, view.y - 0.04, view.heading + 0.03))
    seen = ip.fluent("VERDICT", None)
    task = run(ip, check_letter("michael-desk", wanted, "VERDICT"))
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert seen.value == verdict


def _loading_world(ip: Interpreter) -> SimulatedProcessModule:
    ip.fluent("PRESSED-BUTTON", None)
    speech = SimulatedProcessModule("EXECUTE-SPEECH-ACT", 0.05)
    ip.register_process_module(speech)
    ip.register_process_module(
        SimulatedProcessModule("WAIT-BUTTON", 0.1, effect=lambda a: ip.fluents["PRESSED-BUTTON"].set("red"))
    )
    ip.register_primitive("UPDATE-CONTAINER", lambda ctx, rid, colour: None)
    for name in ("HANDOVER-BEGIN", "HANDOVER-END"):
        ip.register_primitive(name, lambda ctx, rid, act: None)
    ip.register_primitive("EVENT", lambda ctx, kind, **data: None)
    return speech


def test_a_letter_of_the_wrong_colour_is_not_loaded(recipe, recipe_bus, camera_at):
    view, letter = _at_desk("michael-desk", "red")
    camera_at(view, [letter])
    ip = controller(recipe_bus, (view.x, view.y, view.heading))
    speech = _loading_world(ip)
    task = run(ip, load_item("r1", "blue-letter", "the blue letter", "blue", "michael-desk"))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":wrong-letter-colour", task.failure
    assert speech.events("activate") == []  # nobody was asked
    task = run(ip, load_item("r2", "red-letter", "the red letter", "red", "michael-desk"))
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert len(speech.events("activate")) == 1


def test_watching_for_a_person_approaching(recipe, recipe_bus, camera, camera_at):
    start = camera.grabs
    camera_at(
        CameraView(3.0, 10.6, 0.0),
        people=lambda n: (
            [PersonView("jan", max(5.0, 14.0 - 0.5 * (n - start)), 10.9)] if n - start >= 6 else []
        ),
    )
    camera.light = None
    ip = controller(recipe_bus)
    event = ip.fluent("APPROACH-EVENT", None)
    task = run(ip, watch_for_approach("APPROACH-EVENT", 10.0, period=0.1))
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert event.value["class"] == "image-region-with-motion" and len(event.value["bbox"]) == 4
    x, _, w, _ = event.value["bbox"]
    assert 100 < x + w / 2 < 170
    wait_until(lambda: not ok(recipe_bus, "watch", {"action": "list"})["watches"], 3.0, "the watcher stopped")


def test_nobody_approaching_fails_and_stops_the_watcher(recipe, recipe_bus, camera_at):
    camera_at(CameraView(3.0, 10.6, 0.0))
    ip = controller(recipe_bus)
    ip.fluent("APPROACH-EVENT", None)
    task = run(ip, watch_for_approach("APPROACH-EVENT", 2.0, period=0.2))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":nobody-approached"
    wait_until(lambda: not ok(recipe_bus, "watch", {"action": "list"})["watches"], 3.0, "the watcher stopped")


def test_a_server_killed_under_a_running_plan(recipe, recipe_bus, camera_at):
    """SIGKILL of the processing server during the plan's PROCESS-IMAGE: the capture server
    restarts and reconfigures it and retries the request; the plan goes on as if nothing happened."""
    camera_at(SHELF_VIEW)
    ip = controller(recipe_bus)
    retried, stalled = ip.fluent("RETRIED", None), ip.fluent("STALLED", None)
    plan = with_local_fluents(
        [("image-fl", False), ("grab-done-fl", False), ("stall-done-fl", False)],
        seq(
            load_modules("edges", "faults"),
            grab("image-fl", "grab-done-fl"),
            process(
                ":STALL",
                "stall-done-fl",
                image="image-fl",
                outputs={"retried": "RETRIED", "stalled": "STALLED"},
                seconds=1.0,
                server="ip1",
            ),
        ),
    )
    before = server_info(recipe_bus, "ip1")
    killer = threading.Timer(1.0, lambda: os.kill(before["pid"], signal.SIGKILL))
    killer.start()
    task = run(ip, plan)
    killer.join()
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert retried.value is True and stalled.value == 1.0
    after = server_info(recipe_bus, "ip1")
    assert after["pid"] != before["pid"] and {"edges", "faults"} <= set(after["modules"])


def test_a_request_that_kills_its_server_twice_fails_cleanly_and_the_plan_recovers(
    recipe, recipe_bus, camera_at
):
    camera_at(SHELF_VIEW)
    ip = controller(recipe_bus)
    edges = ip.fluent("EDGE-IMAGE", None)

    def look(op, out):
        return seq(
            grab("image-fl", "grab-done-fl"),
            process(op, "done-fl", image="image-fl", outputs={"image": out}, server="ip2"),
        )

    plan = with_local_fluents(
        [("image-fl", False), ("grab-done-fl", False), ("done-fl", False), ("crash-fl", False)],
        seq(
            load_modules("edges", "faults", server="ip2"),
            with_failure_handler(
                look(":CRASH", "crash-fl"), look(":CANNY", "EDGE-IMAGE"), catch=":request-refused"
            ),
        ),
    )
    task = run(ip, plan, timeout=40.0)
    assert task.status is TaskStatus.SUCCEEDED, task.failure
    assert (
        isinstance(edges.value, int)
        and ok(recipe_bus, "image", {"image": edges.value})["source"] == "ip2:canny"
    )


def test_watchers_are_interrupted_when_the_capture_server_goes_down(recipe, recipe_bus, camera_at):
    """Last in this module: it stops the capture server."""
    camera_at(CameraView(3.0, 10.6, 0.0))
    ip = controller(recipe_bus)
    status, watch = ip.fluent("WATCH-STATUS", False), ip.fluent("WATCH-ID", False)
    start = pm_call(
        "START-WATCHING-OUT-FOR-VISUAL-EVENTS",
        **{"class": ":IMAGE-REGION-WITH-MOTION", "status": ref("WATCH-STATUS"), "watch-out": ref("WATCH-ID")},
    )
    task = run(ip, seq(start, wait_for(ref("WATCH-STATUS").eq("interrupted"))), timeout=3.0)
    assert task.status is TaskStatus.RUNNING and status.value == "active" and isinstance(watch.value, int)
    terminate(recipe)
    task = run(ip, task, timeout=10.0)
    assert task.status is TaskStatus.SUCCEEDED and status.value == "interrupted"
