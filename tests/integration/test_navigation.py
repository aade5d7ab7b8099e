"""The navigation skills as processes on the bus: colli's goto with the planner, localization and
door estimator; a closed door; colli killed mid-goto and restarted by the HLI; a 70° kidnap
repaired by active localization; SIGTERM of each skill module.

The systems run without the SRC (`RHINO_SRC=false rhino up`): it would park the robot and
relocalize on its own.
Ground truth (`rhino/world/truth`) is read by the tests only.
"""

from __future__ import annotations

import math
import os
import threading
import time
from pathlib import Path

import pytest

from maps.satd import SatdMap
from tcx import keys, topics
from tcx.actions import ActionClient
from tcx.messages import DoorState, PoseEstimate, SrcEvent, Status, Truth, WorldEvent
from tcx.schema import plain
from tests.support import BusThread, free_port, rhino, spawn, terminate, wait_until

SATD = SatdMap.load()
NAV_MODULES = ["localization", "door_estimator", "planner", "colli", "active_localization"]


class Recorder:
    """What the tests watch on the bus: truth, estimates, door states, world events, status."""

    def __init__(self, bus) -> None:
        self.lock = threading.Lock()
        self.truth: list[dict] = []
        self.poses: list[PoseEstimate] = []
        self.doors: dict[str, DoorState] = {}
        self.events: list[WorldEvent] = []
        self.status: dict[str, Status] = {}
        bus.subscribe(keys.WORLD_TRUTH, Truth, lambda m, _k: self._add(self.truth, m.data))
        bus.subscribe(keys.data("localization", "pose"), PoseEstimate, lambda m, _k: self._add(self.poses, m))
        bus.subscribe(keys.data("door_estimator", "door/*"), DoorState, self._on_door)
        bus.subscribe(keys.WORLD_EVENTS, WorldEvent, lambda m, _k: self._add(self.events, m))
        bus.subscribe(keys.STATUS_ALL, Status, self._on_status)

    def _add(self, lst, item) -> None:
        with self.lock:
            lst.append(item)

    def _on_door(self, m: DoorState, _k: str) -> None:
        with self.lock:
            self.doors[m.door] = m

    def _on_status(self, m: Status, _k: str) -> None:
        with self.lock:
            self.status[m.name] = m

    def last_truth(self) -> dict:
        with self.lock:
            return self.truth[-1] if self.truth else {}

    def collisions(self) -> list[dict]:
        """The world's collision events (what was hit, where), for an assertion's message."""
        with self.lock:
            return [{"t": e.t, **e.data} for e in self.events if e.kind == "collision"]

    def last_pose(self) -> PoseEstimate | None:
        with self.lock:
            return self.poses[-1] if self.poses else None


def start_system(tmp_path: Path, body: str, speed: float = 20.0) -> tuple[BusThread, Recorder, ActionClient]:
    path = tmp_path / "nav.yaml"
    path.write_text(f"name: nav\n{body}")
    env = {
        "RHINO_SRC": "false",
        **({} if "RHINO_SMTP_PORT" in os.environ else {"RHINO_SMTP_PORT": str(free_port())}),
    }
    res = rhino("up", "--scenario", str(path), "--speed", str(speed), "--timeout", "40", env=env)
    if res.returncode != 0:
        rhino("down")
        pytest.fail(f"rhino up failed:\n{res.stderr}")
    tb = BusThread("nav-test")
    rec = Recorder(tb.bus)
    client = ActionClient(tb.bus, "colli", "goto")
    wait_until(lambda: rec.last_pose() and rec.last_truth(), 15, "pose estimates and ground truth")
    return tb, rec, client


def goto(client: ActionClient, goal, timeout: float = 90.0, feedback=None, **extra):
    # `unavailable`: the goal request never reached colli (a fresh session's first query may be lost)
    for _ in range(2):
        done = threading.Event()
        out: list = []
        client.send_goal(
            {"goal": list(goal), **extra}, lambda r, out=out, done=done: (out.append(r), done.set()), feedback
        )
        assert done.wait(timeout), f"goto {goal} did not end within {timeout} s"
        if out[0].reason != "unavailable":
            break
    return out[0]


def hli_state(bus, name: str) -> dict:
    return plain(bus.last(topics.MODULES).modules[name])


# ---------------------------------------------------------------------------- goto, restart
@pytest.fixture(scope="class")
def office(tmp_path_factory):
    tb, rec, client = start_system(tmp_path_factory.mktemp("office"), "robot:\n  pose: [24.0, 6.0, 90]\n")
    yield tb, rec, client
    tb.close()
    rhino("down")


class TestOffice:
    """One system for both: the robot starts in A-117."""

    def test_goto_from_a117_to_michaels_desk_without_collisions(self, office):
        tb, rec, client = office
        goal = SATD.resolve_pose("michael-desk")
        assert rec.last_truth()["room"] == "A-117"
        feedback: list[dict] = []
        res = goto(client, goal, feedback=lambda f: feedback.append(f.data))
        tr = rec.last_truth()
        x, y, heading = tr["pose"]
        est = res.data or {}
        print(
            f"goto michael-desk: {res.status} {res.reason}; truth ({x:.2f}, {y:.2f}, {heading:.1f} deg), "
            f"estimate at the end ({est.get('x', math.nan):.2f}, {est.get('y', math.nan):.2f}, "
            f"{math.degrees(est.get('theta', math.nan)):.1f} deg), {tr['distance']:.1f} m driven, "
            f"{tr['collisions']} collisions; modes {sorted({f['mode'] for f in feedback})}"
        )
        assert res.status == "succeeded", (res.reason, res.data)
        assert tr["collisions"] == 0, rec.collisions()
        assert math.hypot(x - goal[0], y - goal[1]) < 0.3
        assert abs((math.radians(heading) - goal[2] + math.pi) % (2 * math.pi) - math.pi) < math.radians(15.0)
        assert {"office", "doorway", "hallway"} <= {f["mode"] for f in feedback}
        assert feedback and all(set(f) >= {"remaining", "phase", "mode", "x", "y", "theta"} for f in feedback)
        st = rec.status["localization"].info
        assert st["sim_lag"] is not None and st["mode"] == "tracking"

    def test_colli_killed_mid_goto_the_client_learns_it_and_a_restarted_colli_drives_again(self, office):
        tb, rec, client = office
        wait_until(lambda: hli_state(tb.bus, "colli")["state"] == "up", 15, "the HLI watching colli")
        before = hli_state(tb.bus, "colli")["restarts"]
        done = threading.Event()
        out: list = []
        moving = threading.Event()
        client.send_goal(
            {"goal": list(SATD.resolve_pose("oleg-desk"))},
            lambda r: (out.append(r), done.set()),
            lambda f: moving.set() if f.data.get("mode") in ("doorway", "hallway") else None,
        )
        assert moving.wait(60), "the robot never left the office"
        assert rhino("kill", "colli").returncode == 0
        assert done.wait(5.0), "the client did not learn that colli died"
        assert out[0].status == "failed" and out[0].reason == "server-lost"
        wait_until(
            lambda: abs(rec.last_truth()["velocity"][0]) < 0.02, 10, "the dead-man switch to stop the robot"
        )
        wait_until(
            lambda: (
                hli_state(tb.bus, "colli")["restarts"] > before
                and hli_state(tb.bus, "colli")["state"] == "up"
            ),
            15,
            "the HLI to restart colli",
        )
        assert client.wait_server(10.0)  # the restarted colli's routes
        res = goto(client, SATD.resolve_pose("oleg-desk"))
        assert res.status == "succeeded", (res.reason, res.data)
        assert rec.last_truth()["collisions"] == 0, rec.collisions()


# ---------------------------------------------------------------------------- closed door
@pytest.mark.slow  # ~14 s; Fig. 1.3 (b) keeps a closed door in the default run
def test_goto_behind_a_closed_door_fails_unreachable_and_succeeds_once_it_opens(tmp_path):
    tb, rec, client = start_system(tmp_path, "robot:\n  pose: [13.5, 10.6, 0]\ndoors:\n  A-120: closed\n")
    try:
        res = goto(client, SATD.resolve_pose("michael-desk"))
        print(
            f"goto behind the closed door: {res.status} {res.reason} {res.data}; doors seen: "
            f"{ {d: s.state for d, s in rec.doors.items()} }"
        )
        assert res.status == "failed" and res.reason == "unreachable", (res.reason, res.data)

        def belief() -> dict:
            return tb.bus.call(
                keys.srv("door_estimator", "register"), {"client": "nav-test", "doors": ["A-120"]}
            ).data["doors"]["A-120"]

        assert belief()["state"] == "closed"
        assert rhino("world", "door", "A-120", "open").returncode == 0
        wait_until(lambda: belief()["state"] == "open", 30, "the door estimator to see the door open")

        # published as a change too (after an `ajar` while the door swung); the sample may still be on its way
        def published() -> str | None:
            with rec.lock:
                return rec.doors["A-120"].state if "A-120" in rec.doors else None

        wait_until(lambda: published() == "open", 5, "the open door to be published")
        res = goto(client, SATD.resolve_pose("michael-desk"))
        assert res.status == "succeeded", (res.reason, res.data)
        assert rec.last_truth()["collisions"] == 0, rec.collisions()
    finally:
        tb.close()
        rhino("down")


# ---------------------------------------------------------------------------- kidnap
def kidnap_and_localize(tmp_path: Path, kidnap: str, while_driving: bool = False, **goal) -> None:
    """Kidnap the robot (`kidnap`: the scenario's kidnap mapping) standing in the hallway or driving
    down it, run active localization with `goal`, and check that it finds the robot again. The
    standing kidnap fires on a trace event the test publishes in the SRC's place (`when: {event: ...}`)."""
    trigger = "{robot_near: hallway-east}" if while_driving else "{event: test-kidnap}"
    tb, rec, client = start_system(
        tmp_path,
        f"robot:\n  pose: [{21.0 if while_driving else 20.0}, 10.6, "
        f"{0 if while_driving else 180}]\n"
        f"events:\n  - {{when: {trigger}, kidnap: {kidnap}}}\n",
    )
    try:
        if while_driving:
            res = goto(
                client, [27.5, 10.6, 0.0]
            )  # fails (localization-lost) or succeeds once the filter recovers
            how = (
                "during a goto "
                f"({res.status} {res.reason}{'' if res.status == 'succeeded' else ' ' + str(res.data)})"
            )
        else:

            def kick() -> bool:  # re-sent: the first samples of a new publisher may be lost
                tb.bus.publish(
                    keys.data("src_agent", "trace"),
                    SrcEvent(rec.last_pose().t, time.time(), "test-kidnap", {}),
                )
                return any(e.kind == "kidnap" for e in rec.events)

            wait_until(kick, 10, "the kidnap", step=0.3)
            how = "standing"
        wait_until(lambda: any(e.kind == "kidnap" for e in rec.events), 30, f"the kidnap ({how})")
        t_k = next(e.t for e in rec.events if e.kind == "kidnap")
        wait_until(lambda: rec.last_pose().t > t_k + 3.0, 20, "estimates after the kidnap")
        loc = ActionClient(tb.bus, "active_localization", "localize")
        assert loc.wait_server(10.0)
        done = threading.Event()
        out: list = []
        feedback: list[dict] = []
        loc.send_goal(
            {"max_steps": 6, **goal}, lambda r: (out.append(r), done.set()), lambda f: feedback.append(f.data)
        )
        assert done.wait(120), "active localization did not end"
        loc_res = out[0]
        time.sleep(0.5)
        est, tr = rec.last_pose(), rec.last_truth()
        tx, ty, th = tr["pose"]
        err = math.hypot(est.x - tx, est.y - ty)
        herr = abs((est.theta - math.radians(th) + math.pi) % (2 * math.pi) - math.pi)
        moves = [f["move"] for f in feedback if f.get("move")]
        print(
            f"kidnap {kidnap} at t={t_k:.1f} {how}: localize {goal or ''} {loc_res.status} {loc_res.reason} "
            f"after moves {moves}; estimate {err * 100:.1f} cm / {math.degrees(herr):.1f} deg off the truth"
        )
        assert loc_res.status == "succeeded", (loc_res.reason, loc_res.data)
        assert err < 0.2 and herr < math.radians(5.0)
        assert rec.last_truth()["collisions"] == 0, rec.collisions()
    finally:
        tb.close()
        rhino("down")


@pytest.mark.parametrize(
    "while_driving",
    [False, pytest.param(True, marks=pytest.mark.slow)],  # driving: -m slow (the suite's budget)
    ids=["standing", "driving"],
)
def test_active_localization_repairs_a_70_degree_kidnap(tmp_path, while_driving):
    """The robot is turned by 70 degrees behind odometry's back (the book's §6.4.4 incident)."""
    kidnap_and_localize(tmp_path, "{rotate: 70}", while_driving)


@pytest.mark.slow  # ~14 s; the kidnap tests above keep active localization in the default run
def test_active_localization_from_a_uniform_belief_finds_a_carried_robot(tmp_path):
    """Turned and carried 3 m west and 1.5 m north, beyond the tracking's own search: the SRC's
    relocalization (`global: true`, book §6.4.4) starts from a uniform belief and moves until one
    maximum is left."""
    kidnap_and_localize(tmp_path, "{rotate: 70, move: [-3.0, 1.5]}", max_steps=8, **{"global": True})


# ---------------------------------------------------------------------------- lifecycle
@pytest.mark.parametrize("name", NAV_MODULES)
def test_sigterm_ends_a_navigation_module_within_two_seconds(router, test_bus, name):
    proc = spawn("-m", f"modules.{name}", env={"RHINO_CLOCK": "wall"})
    try:
        wait_until(lambda: name in test_bus.alive_modules(0.3), 20.0, f"{name} alive")
        took = terminate(proc)
    finally:
        terminate(proc)
    assert proc.returncode == 0, proc.stderr.read()
    assert took < 2.0, f"{name} took {took:.2f} s"
