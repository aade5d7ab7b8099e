"""The functional layer as a user runs it: `rhino up` (supervisord, one process per module),
the emulated hardware seen through the servers, exogenous events, `rhino down`."""

from __future__ import annotations

import json
import math
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from maps import b21
from maps.raycast import Segments, cast
from maps.satd import LASER_HEIGHT, SatdMap
from tcx import keys
from tcx.messages import Bumpers, ButtonPress, LaserScan, Odometry, SonarScan, Truth, Velocity, floats
from tests.support import BusThread, rhino, wait_until

SATD = SatdMap.load()
CMD_VEL = keys.data("base_server", "cmd_vel")


class Latest:
    """The newest message on a key, and all of them, collected on the test bus."""

    def __init__(self, bus, key, cls):
        self.items: list = []
        self.lock = threading.Lock()
        bus.subscribe(key, cls, self._on)

    def _on(self, msg, _key):
        with self.lock:
            self.items.append(msg)

    def latest(self):
        with self.lock:
            return self.items[-1] if self.items else None

    def clear(self):
        with self.lock:
            self.items.clear()


def scenario_file(tmp_path: Path, name: str, body: str) -> str:
    path = tmp_path / f"{name}.yaml"
    path.write_text(f"name: {name}\nspeed: 10\n{body}")
    return str(path)


def start(tmp_path: Path, body: str, speed: float = 10.0) -> BusThread:
    """`rhino up` with a scenario, without the SRC (it would park the robot, and these tests
    drive it themselves); a test bus."""
    res = rhino(
        "up",
        "--scenario",
        scenario_file(tmp_path, "t", body),
        "--speed",
        str(speed),
        "--timeout",
        "30",
        env={"RHINO_SRC": "false"},
    )
    if res.returncode != 0:
        rhino("down")
        pytest.fail(f"rhino up failed:\n{res.stderr}")
    return BusThread()


@pytest.fixture()
def up(tmp_path):
    """Start the system with a scenario; yields a test bus; always `rhino down`."""
    started: list[BusThread] = []

    def up_with(body: str, speed: float = 10.0) -> BusThread:
        started.append(start(tmp_path, body, speed))
        return started[-1]

    yield up_with
    for tb in started:
        tb.close()
    rhino("down")


def test_up_brings_every_module_alive_status_lists_them_and_down_leaves_nothing():
    t0 = time.monotonic()
    res = rhino("up", "--speed", "10", "--timeout", "30")
    took = time.monotonic() - t0
    try:
        assert res.returncode == 0, res.stderr
        assert took < 10.0, f"start-up took {took:.1f} s"
        st = json.loads(rhino("status", "--json").stdout)
        names = {m["name"] for m in st["modules"]}
        assert {
            "world",
            "map_server",
            "base_server",
            "laser_server",
            "sonar_server",
            "camera_server",
            "pantilt_server",
            "buttons_server",
            "speech_server",
        } <= names
        for m in st["modules"]:
            assert m["pid"] and m["alive"] and m["state"] == "running", m
        pids = [m["pid"] for m in st["modules"]]
    finally:
        down = rhino("down")
    assert down.returncode == 0, down.stderr
    for pid in pids:
        assert (
            not Path(f"/proc/{pid}").exists()
            or "Z" in Path(f"/proc/{pid}/stat").read_text().split(")")[-1].split()[0]
        )


@pytest.mark.slow  # ~10 s; the recording tests run the in-process host in the default run
def test_inproc_hosts_every_module_in_one_process():
    res = rhino("up", "--inproc", "--speed", "10", "--timeout", "30")
    try:
        assert res.returncode == 0, res.stderr
        mods = {m["name"]: m for m in json.loads(rhino("status", "--json").stdout)["modules"]}
        from modules.registry import HOSTED as MODULES

        hosted = [m for n, m in mods.items() if n in MODULES]
        assert len(hosted) == len(MODULES) and all(
            m["alive"] and m["hosted"] == "inproc" and m["process"] == "RUNNING" for m in hosted
        ), hosted
        assert len({m["pid"] for m in hosted}) == 1 and mods["world"]["pid"] != hosted[0]["pid"]
    finally:
        assert rhino("down").returncode == 0


def predicted_ranges(pose, doors):
    boxes = [b for b in SATD.boxes() if b.seen_at(LASER_HEIGHT)]
    segs = Segments.from_boxes(boxes)
    leaves = [(*SATD.doors[n].hinge, *SATD.doors[n].leaf_end(math.radians(a))) for n, a in doors.items()]
    segs = segs + Segments.from_lines(leaves, -2)
    x, y, th = pose
    r, _ = cast((x, y), th + b21.laser_angles(), segs, b21.LASER_RANGE)
    return r


def test_sonars_see_a_table_top_that_the_lasers_miss(up):
    ax, ay, ath = SATD.resolve_pose("michael-desk")
    tb = up(f"robot:\n  pose: [{ax + 0.1:.2f}, {ay:.2f}, {math.degrees(ath):.1f}]\n")
    lasers = Latest(tb.bus, keys.data("laser_server", "scan"), LaserScan)
    sonars = Latest(tb.bus, keys.data("sonar_server", "scan"), SonarScan)
    wait_until(lambda: len(lasers.items) > 5 and len(sonars.items) > 5, 10, "scans")
    ahead_laser = np.median([floats(s.ranges)[180] for s in lasers.items[-5:]])
    ahead_sonar = np.median([floats(s.ranges)[0] for s in sonars.items[-5:]])
    desk_edge = ax + 0.1 - SATD.furniture["michael-desk"].footprint()[2]
    assert ahead_sonar == pytest.approx(desk_edge, abs=0.15)
    assert ahead_laser > desk_edge + 0.5  # between the legs to the wall behind


def test_a_door_closed_by_the_cli_blocks_the_doorway(up):
    tb = up("robot:\n  pose: [10.6, 9.6, -90]\n")
    truth = Latest(tb.bus, keys.WORLD_TRUTH, Truth)
    bumpers = Latest(tb.bus, keys.data("base_server", "bumpers"), Bumpers)
    wait_until(lambda: truth.latest(), 10, "ground truth")
    res = rhino("world", "door", "A-120", "close")
    assert res.returncode == 0, res.stderr
    wait_until(lambda: truth.latest().data["doors"]["A-120"] < 1.0, 15, "the door to swing shut")
    stop = threading.Event()

    def forward():
        while not stop.is_set():
            tb.bus.publish(CMD_VEL, Velocity(0.3, 0.0))
            time.sleep(0.01)

    th = threading.Thread(target=forward, daemon=True)
    th.start()
    try:
        wait_until(lambda: any(any(b.contacts) for b in bumpers.items[-3:]), 20, "the bumper to hit the door")
    finally:
        stop.set()
        th.join()
    tr = truth.latest().data
    assert tr["pose"][1] > SATD.south_wall_y[0]  # still outside A-120
    assert tr["room"] != "A-120"
    # and an open door lets the robot in
    assert rhino("world", "door", "A-120", "open").returncode == 0
    wait_until(lambda: truth.latest().data["doors"]["A-120"] > 85.0, 15, "the door to open")
    stop.clear()
    th = threading.Thread(target=forward, daemon=True)
    th.start()
    try:
        wait_until(lambda: truth.latest().data["room"] == "A-120", 30, "the robot to enter A-120")
    finally:
        stop.set()
        th.join()


def test_loading_a_letter_by_button_press_moves_it_into_the_robot(up):
    ax, ay, ath = SATD.resolve_pose("meeting-table")
    tb = up(
        f"robot:\n  pose: [{ax:.2f}, {ay:.2f}, {math.degrees(ath):.1f}]\n"
        "people:\n  - {name: wolfram, response: 3}\n"
        "items:\n  - {id: red-letter, kind: letter, color: red, at: meeting-table}\n"
    )
    presses = Latest(tb.bus, keys.data("buttons_server", "press"), ButtonPress)
    truth = Latest(tb.bus, keys.WORLD_TRUTH, Truth)
    wait_until(lambda: truth.latest(), 10, "ground truth")
    assert truth.latest().data["items"]["red-letter"] == "meeting-table"
    reply = tb.bus.call(
        keys.srv("speech_server", "say"),
        {
            "text": "Please put the red letter into my container and press the red button",
            "act": {"act": "load", "item": "red-letter"},
        },
    )
    assert reply.ok
    wait_until(lambda: presses.latest(), 20, "a button press")
    assert presses.latest().colour == "red"
    wait_until(lambda: truth.latest().data["items"]["red-letter"] == "robot", 5, "the letter in the robot")


@pytest.mark.slow  # ~11 s; colli's goto along places is in the navigation and museum tests
def test_rhino_drive_takes_the_robot_along_a_route(up):
    up("robot:\n  pose: [24.0, 6.0, 90]\n", speed=20)
    res = rhino("drive", "hallway-east", "parking", timeout=120)
    assert res.returncode == 0, res.stderr
    assert "arrived" in res.stderr


@pytest.fixture(scope="class")
def hallway(tmp_path_factory: pytest.TempPathFactory):
    """The system of `TestInTheHallway`, up for the class's tests."""
    tb = start(tmp_path_factory.mktemp("hallway"), "robot:\n  pose: [15.0, 10.6, 0]\n")
    yield tb
    tb.close()
    rhino("down")


class TestInTheHallway:
    """One system (no SRC) with the robot standing in the hallway at (15.0, 10.6) facing east,
    shared by the tests that only look at it or drive it themselves; the bumper test, which
    leaves the robot against the wall, runs last."""

    def test_laser_sees_the_walls_where_the_map_predicts_them(self, hallway: BusThread) -> None:
        tb = hallway
        scans = Latest(tb.bus, keys.data("laser_server", "scan"), LaserScan)
        truth = Latest(tb.bus, keys.WORLD_TRUTH, Truth)
        wait_until(lambda: scans.latest() and truth.latest(), 10, "a scan and ground truth")
        scan, tr = scans.latest(), truth.latest().data
        measured = floats(scan.ranges)
        assert measured.shape == (360,) and scan.angle_min == pytest.approx(-math.pi)
        x, y, heading_deg = tr["pose"]  # ground truth reports headings in degrees
        expected = predicted_ranges((x, y, math.radians(heading_deg)), tr["doors"])
        seen = expected < b21.LASER_RANGE - 0.1
        err = np.abs(measured[seen] - expected[seen])
        assert seen.sum() > 100
        assert np.mean(err < 0.08) > 0.9, f"only {np.mean(err < 0.08):.2f} of beams within 8 cm"
        assert 0.003 < np.median(err) < 0.05  # noisy, but not ground truth passed through

    def test_camera_grab_returns_a_real_image_by_id(self, hallway: BusThread) -> None:
        tb = hallway
        wait_until(lambda: "camera_server" in tb.bus.alive_modules(0.3), 10, "camera_server")
        reply = tb.bus.call(
            keys.srv("camera_server", "grab"), {"width": 320, "height": 240, "colour": True}, timeout=5
        )
        assert reply.ok, reply.error
        img = np.frombuffer(reply.data["data"], dtype=np.uint8).reshape(240, 320, 3)
        assert img.std() > 10  # walls, door, floor: not blank, not constant
        again = tb.bus.call(keys.srv("camera_server", "image"), {"id": reply.data["id"]})
        assert again.ok and again.data["data"] == reply.data["data"]
        bad = tb.bus.call(keys.srv("camera_server", "grab"), {"width": 33, "height": 7})
        assert not bad.ok and "unsupported size" in bad.error

    def test_the_world_holds_sim_time_while_a_critical_module_lags(self, hallway: BusThread) -> None:
        tb = hallway
        from tcx.messages import Progress

        def world_info():
            return tb.bus.call(keys.srv("world", "info"), {}).data

        wait_until(lambda: world_info()["t"] > 2.0, 10, "sim time to run")
        slow = BusThread("slow-localization")
        try:
            slow.bus.declare_alive(
                "src_agent"
            )  # stands in for the (stopped) SRC, a module the world waits for
            behind = world_info()["t"] - 3.0

            def report(t):  # re-sent: the first samples of a new peer may be lost
                slow.bus.publish(keys.progress("src_agent"), Progress("src_agent", t))
                return True

            wait_until(
                lambda: report(behind) and world_info()["held_for"] == ["src_agent"],
                5,
                "the world to hold for the SRC",
            )
            t1 = world_info()["t"]
            time.sleep(0.5)
            assert world_info()["t"] == t1  # held: time stands still while the module lags
            # it catches up and keeps up: time runs again
            wait_until(
                lambda: report(world_info()["t"]) and world_info()["t"] > t1 + 1.0, 5, "sim time to resume"
            )
            wait_until(
                lambda: report(0.0) and world_info()["held_for"] == ["src_agent"],
                5,
                "the world to hold again",
            )
        finally:
            slow.close()  # a module that dies does not hold the world
        t2 = world_info()["t"]
        wait_until(lambda: world_info()["t"] > t2 + 1.0, 5, "sim time to resume after the module died")

    def test_bumper_fires_on_contact_and_speeds_respect_the_limits(self, hallway: BusThread) -> None:
        tb = hallway
        odo = Latest(tb.bus, keys.data("base_server", "odometry"), Odometry)
        bumpers = Latest(tb.bus, keys.data("base_server", "bumpers"), Bumpers)
        truth = Latest(tb.bus, keys.WORLD_TRUTH, Truth)
        wait_until(lambda: odo.latest(), 10, "odometry")
        stop = threading.Event()

        def command(v, w):
            while not stop.is_set():
                tb.bus.publish(CMD_VEL, Velocity(v, w))
                time.sleep(0.01)

        # 1. over-commanded speed along the hallway: reaches but never exceeds 0.95 m/s
        th = threading.Thread(target=command, args=(3.0, 0.0), daemon=True)
        odo.clear()
        th.start()
        wait_until(lambda: odo.latest() and odo.latest().x > 20.0, 20, "the robot to drive 5 m")
        stop.set()
        th.join()
        vs = [(m.t, m.v) for m in odo.items]
        assert max(v for _, v in vs) == pytest.approx(b21.MAX_SPEED, abs=0.05)
        assert max(v for _, v in vs) <= b21.MAX_SPEED * 1.05
        accel = max((v2 - v1) / (t2 - t1) for (t1, v1), (t2, v2) in zip(vs, vs[1:]) if t2 > t1)
        assert accel <= b21.MAX_ACCEL * 1.3
        # 2. the dead-man switch stops the base when commands stop
        wait_until(lambda: abs(odo.latest().v) < 0.02, 5, "the dead-man stop")
        # 3. drive north into the hallway wall: the bumper fires and the robot stops
        stop.clear()
        th = threading.Thread(target=command, args=(0.0, 0.8), daemon=True)
        th.start()
        wait_until(
            lambda: (
                truth.latest() and abs(math.sin(math.radians(truth.latest().data["pose"][2])) - 1.0) < 0.05
            ),
            10,
            "the robot to face north",
        )
        stop.set()
        th.join()
        stop.clear()
        th = threading.Thread(target=command, args=(0.4, 0.0), daemon=True)
        th.start()
        try:
            wait_until(lambda: any(any(b.contacts) for b in bumpers.items[-3:]), 20, "a bumper contact")
        finally:
            stop.set()
            th.join()
        y = truth.latest().data["pose"][1]
        assert y < SATD.hallway.y1 - b21.RADIUS + 0.05  # stopped by the wall, not through it
