"""The whole system on the museum map (book §6.2, MINERVA): `rhino up --map museum` with a
scenario full of visitors. One system for every assertion: all modules alive on the museum, the
rope barrier that the sonars hear and the lasers look under, plans and a goto to exhibits by
their names through the crowd, and `rhino down` leaving nothing behind.

Without the SRC (`RHINO_SRC=false`): the courier has nothing to do in a museum.
"""

from __future__ import annotations

import json
import math
import threading
from pathlib import Path

import numpy as np
import pytest

from maps.satd import SatdMap
from tcx import keys
from tcx.actions import ActionClient
from tcx.messages import LaserScan, SonarScan, Truth, floats
from tests.support import BusThread, rhino, wait_until

MUSEUM = SatdMap.load("museum")
MAP_READERS = (
    "world",
    "map_server",
    "localization",
    "planner",
    "colli",
    "door_estimator",
    "active_localization",
)
START = MUSEUM.resolve_pose("john-bull-locomotive")  # its presentation pose, facing the rope
SCENARIO = f"""name: museum-test
map: museum
speed: 20
clock: "12:00"
seed: 5
robot:
  pose: [{START[0]}, {START[1]}, {math.degrees(START[2]):.1f}]
visitors:
  attracted: 0.3
  schedule: [["10:00", 15]]
"""


class Watch:
    """The newest messages of the keys the test reads."""

    def __init__(self, bus) -> None:
        self.lock = threading.Lock()
        self.lasers: list[LaserScan] = []
        self.sonars: list[SonarScan] = []
        self.truth: list[dict] = []
        bus.subscribe(keys.data("laser_server", "scan"), LaserScan, lambda m, _k: self._add(self.lasers, m))
        bus.subscribe(keys.data("sonar_server", "scan"), SonarScan, lambda m, _k: self._add(self.sonars, m))
        bus.subscribe(keys.WORLD_TRUTH, Truth, lambda m, _k: self._add(self.truth, m.data))

    def _add(self, items: list, msg) -> None:
        with self.lock:
            items.append(msg)
            del items[:-50]

    def last(self, items: list, n: int = 1) -> list:
        with self.lock:
            return list(items[-n:])


@pytest.fixture(scope="module")
def museum(tmp_path_factory):
    path = Path(tmp_path_factory.mktemp("museum")) / "museum-test.yaml"
    path.write_text(SCENARIO)
    args = ["up", "--map", "museum", "--scenario", str(path), "--speed", "20", "--timeout", "40"]
    up = rhino(*args, env={"RHINO_SRC": "false"}, timeout=90)
    if up.returncode != 0:
        rhino("down")
        pytest.fail(f"rhino up --map museum failed:\n{up.stderr}")
    tb = BusThread("museum-test")
    watch = Watch(tb.bus)
    pids: list[int] = []
    try:
        status = json.loads(rhino("status", "--json").stdout)
        pids = [m["pid"] for m in status["modules"] if m["pid"]]
        wait_until(
            lambda: len(watch.lasers) > 5 and len(watch.sonars) > 5 and watch.truth, 15, "scans and truth"
        )
        yield tb, watch, status
    finally:
        tb.close()
        down = rhino("down")
    assert down.returncode == 0, down.stderr
    assert pids and not [pid for pid in pids if _running(pid)]  # `rhino down` leaves nothing


def _running(pid: int) -> bool:
    stat = Path(f"/proc/{pid}/stat")
    try:
        return stat.read_text().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False


def test_every_module_is_alive_and_reads_the_museum_map(museum):
    tb, watch, status = museum
    assert status["up"] and status["modules"]
    for m in status["modules"]:
        if m["name"] != "src_agent":  # switched off (RHINO_SRC=false)
            assert m["alive"] and m["state"] == "running", m
    for name in MAP_READERS:
        reply = tb.bus.call(keys.srv(name, "params"), {}, timeout=3.0)
        assert reply.ok and reply.data["map"] == "museum", (name, reply)
    truth = watch.last(watch.truth)[0]
    assert truth["room"] == "exhibition-hall" and len(truth["visitors"]) == 15


def test_the_lasers_look_under_a_rope_that_the_sonars_hear(museum):
    _tb, watch, _status = museum
    rope = MUSEUM.furniture["rope-locomotive"].footprint()
    plinth = MUSEUM.exhibits["john-bull-locomotive"].footprint()
    to_rope = START[1] - rope[3]  # facing south, the rope's north face ahead
    to_plinth = START[1] - plinth[3]
    ahead_laser = np.median([floats(s.ranges)[180] for s in watch.last(watch.lasers, 5)])
    ahead_sonar = np.median([floats(s.ranges)[0] for s in watch.last(watch.sonars, 5)])
    assert ahead_sonar == pytest.approx(to_rope, abs=0.15)
    assert ahead_laser == pytest.approx(to_plinth, abs=0.1)  # under the rope, to the plinth behind it
    assert ahead_laser > ahead_sonar + 0.5


def test_the_planner_plans_to_exhibits_by_name(museum):
    tb, _watch, _status = museum
    start = [START[0], START[1]]
    for name in ("television", "eniac-panel", "corliss-engine"):  # both galleries, behind a rope
        reply = tb.bus.call(keys.srv("planner", "plan"), {"start": start, "place": name}, timeout=15.0)
        assert reply.ok and reply.data["reachable"], (name, reply.error)
        end = reply.data["path"][-1]
        goal = MUSEUM.resolve_pose(name)  # the presentation pose
        assert math.hypot(end[0] - goal[0], end[1] - goal[1]) < 0.3, (name, end)
    reply = tb.bus.call(keys.srv("planner", "plan"), {"start": start, "place": "mona-lisa"}, timeout=5.0)
    assert not reply.ok and "unknown place 'mona-lisa'" in reply.error


def test_a_goto_to_an_exhibit_by_name_through_the_visitors(museum):
    tb, watch, _status = museum
    client = ActionClient(tb.bus, "colli", "goto")
    assert client.wait_server(10.0)
    goal = MUSEUM.resolve_pose("model-t")  # its presentation pose
    for _ in range(2):  # `unavailable`: a fresh session's first query may be lost
        done = threading.Event()
        out: list = []
        client.send_goal({"place": "model-t"}, lambda r, out=out, done=done: (out.append(r), done.set()))
        assert done.wait(40.0), "goto model-t did not end"
        if out[0].reason != "unavailable":
            break
    res = out[0]
    truth = watch.last(watch.truth)[0]
    x, y, heading = truth["pose"]
    assert res.status == "succeeded", (res.reason, res.data, truth["pose"])
    assert math.hypot(x - goal[0], y - goal[1]) < 0.3
    assert abs((math.radians(heading) - goal[2] + math.pi) % (2 * math.pi) - math.pi) < math.radians(15.0)
    assert len(truth["visitors"]) == 15 and truth["collisions"] == 0
