"""The operator console in a real terminal: `rhino console` in tmux panes next to a running courier.

tmux is the terminal (a pseudo-terminal the console draws on, with keys typed at it); a pane is
captured as text. One system (Fig. 1.3 (a) at speed 20) serves every test: the console shows
every pane at 100×30 and at 200×60 (a wider map, every room named) and follows the robot (sim
time shown without lag, ROBOT-X and the map changing, at most a tenth of a core); it gives the
SRC a request, moves a door in the world and kills and restarts modules, each confirmed; a
recording is replayed with a time slider and no actions.
"""

from __future__ import annotations

import re
import shutil
import sys
import threading
import time

import psutil
import pytest

from maps.satd import SatdMap
from modules.recorder.writer import McapRecorder
from tcx import topics
from tcx.codec import encode
from tcx.config import run_dir
from tcx.messages import MapDescription, PoseEstimate, SrcEvent, Truth
from tcx.supervisor import Supervisor
from tests.integration.faults_support import CourierRun, Pane, robot_x
from tests.support import ROOT, rhino, wait_until

pytestmark = pytest.mark.skipif(
    shutil.which("tmux") is None, reason="needs tmux (apt-get install tmux; see README)"
)
CONSOLE = [sys.executable, "-m", "rhino_cli.main", "console"]
ARROWS = "→↗↑↖←↙↓↘"
ROOMS = [f"A-{n}" for n in range(110, 123)]
SIZES = ((100, 30), (200, 60))
CPU_WINDOW = 8.0  # wall s the console's CPU time is measured over (while the robot fetches a letter)
CPU_SHARE = 0.10  # of one core, at speed 20


def map_box(screen: str) -> list[str]:
    """The map: the lines of the map pane under its clock line, cut at its right border."""
    lines = screen.splitlines()
    top = next(i for i, line in enumerate(lines) if "a-wing" in line)
    right = lines[top].index("╮")
    bottom = next(i for i in range(top + 1, len(lines)) if lines[i].startswith("╰"))
    return [line[1:right] for line in lines[top + 2 : bottom]]


def sim_shown(screen: str) -> float | None:
    """Sim time on the map pane's clock line."""
    m = re.search(r"^│t=(\d+\.\d) s ", screen, re.MULTILINE)
    return float(m.group(1)) if m else None


def slider_at(screen: str) -> float | None:
    m = re.search(r"^ [▶‖] +(\d+\.\d) s ", screen, re.MULTILINE)
    return float(m.group(1)) if m else None


def shows_everything(screen: str) -> bool:
    if "a-wing" not in screen or robot_x(screen) is None:
        return False
    drawn = "\n".join(map_box(screen))
    return (
        all(room in drawn for room in ROOMS)
        and any(a in drawn for a in ARROWS)
        and all(w in screen for w in ("modules", "fluents", "plan", "events", "requests"))
        and "▶ (" in screen  # the running tasks
    )


def the_console_process(pane: Pane) -> psutil.Process:
    proc = psutil.Process(pane.pid())
    return next(
        p for p in [proc, *proc.children(recursive=True)] if "rhino_cli.main" in " ".join(p.cmdline())
    )


def wait_for(pane: Pane, what: str, *texts: str, timeout: float = 10.0) -> str:
    """The first screen showing every one of `texts`."""
    screens = [""]

    def shown() -> str | None:
        screens.append(pane.capture())
        return screens[-1] if all(t in screens[-1] for t in texts) else None

    try:
        return wait_until(shown, timeout, what, step=0.2)
    except AssertionError as exc:
        raise AssertionError(f"{exc}; the pane showed:\n{screens[-1]}") from None


def act(pane: Pane, key: str, prompt: str, answer: str) -> None:
    """An action: its key, its arguments once the dialog asks, then yes."""
    pane.keys(key)
    wait_for(pane, f"the dialog of {key!r}", prompt)
    pane.keys(answer, literal=True)
    pane.keys("Enter")
    wait_for(pane, f"the confirmation of {key!r} {answer}", "Yes (y)")
    pane.keys("y")


@pytest.fixture(scope="module")
def courier():
    run = CourierRun(ROOT / "scenarios" / "fig-1-3-a.yaml", speed=20)
    yield run
    run.close()


@pytest.fixture(scope="module")
def big(courier):
    """The 200×60 console the action tests type at (kept open from the first test on)."""
    pane = Pane(CONSOLE, *SIZES[1])
    yield pane
    pane.close()


@pytest.mark.slow  # ~35 s of a delivery at speed 20; the console's actions stay in the default run
def test_the_console_scales_to_the_terminal_and_follows_the_robot_at_speed_20(courier, big):
    small = Pane(CONSOLE, *SIZES[0])
    try:
        firsts = [
            wait_until(
                lambda p=p: shows_everything(s := p.capture()) and s, 40, f"every pane at {size}", step=0.5
            )
            for p, size in ((small, SIZES[0]), (big, SIZES[1]))
        ]
        for screen, (width, height) in zip(firsts, SIZES):
            lines = screen.splitlines()
            assert len(lines) <= height and all(len(line) <= width for line in lines)
            assert "┬" in "".join(map_box(screen))  # walls joined
        narrow, wide = (map_box(s) for s in firsts)
        assert len(wide[0]) > 1.8 * len(narrow[0]) and len(wide) > 1.8 * len(narrow)  # the map scales
        small.keys("q")
        wait_until(lambda: not small.alive(), 10, "q to close the console")
    finally:
        small.close()
    # the scenario's jobs done, a new one: the robot fetches the letter from Michael's desk while
    # the console is watched and its CPU time counted (the request from outside: an action's own
    # cost — a bus session, a dialog, a notification — is not the console's steady cost)
    courier.wait_delivered(2, 90)
    assert rhino("request", "red-letter", "wolfram-desk", "--at", "michael-desk").returncode == 0
    console = the_console_process(big)
    before, t0 = console.cpu_times(), time.monotonic()
    seen, lags = [], []
    while time.monotonic() - t0 < CPU_WINDOW:
        time.sleep(0.5)
        truth = courier.harness.sim_time()
        seen.append(big.capture())
        if sim_shown(seen[-1]) is not None:
            lags.append(truth - sim_shown(seen[-1]))
    after = console.cpu_times()
    share = (after.user + after.system - before.user - before.system) / (time.monotonic() - t0)
    print(f"CONSOLE CPU at speed 20, 200×60: {share:.1%} of one core over {CPU_WINDOW:.0f} s")
    print("\n".join(seen[len(seen) // 4].splitlines()))  # what the operator saw
    assert share <= CPU_SHARE
    assert any("request-received" in s for s in seen)  # the event log
    assert lags and max(lags) < 20.0, lags  # sim s behind the world (a wall second at speed 20): no lag
    assert len({robot_x(s) for s in seen} - {None}) >= 3  # ROBOT-X follows the robot
    assert len({tuple(map_box(s)) for s in seen}) >= 3  # the robot moves across the map
    assert any("∙" in "".join(map_box(s)) for s in seen)  # the planner's route to the goal


def test_a_request_typed_at_the_console_reaches_the_src(courier, big):
    act(big, "n", "request:", "green-book librarian-desk --at jan-desk")
    wait_until(
        lambda: any(e.data.get("item") == "green-book" for e in courier.events("request-received")),
        20,
        "the SRC to receive the request",
    )
    wait_for(big, "the outcome in the event log", "rhino request green-book librarian-desk")


def test_a_door_moved_from_the_console_moves_in_the_world(courier, big):
    doors: dict[str, float] = {}
    lock = threading.Lock()

    def on_truth(msg: Truth, _key: str) -> None:
        with lock:
            doors.update(msg.data.get("doors", {}))

    def angle() -> float | None:
        with lock:
            return doors.get("A-117")  # a door the scenario leaves alone

    courier.bus.on(topics.WORLD_TRUTH, on_truth, latest=True)
    wait_until(lambda: (angle() or 0) > 45, 20, "A-117 open in the world", step=0.2)
    act(big, "d", "door: ROOM", "A-117 close")
    wait_until(lambda: angle() < 5, 30, "A-117 closed in the world", step=0.2)  # a person's speed
    act(big, "d", "door: ROOM", "A-117")  # no state: the other way round
    wait_until(lambda: angle() > 45, 30, "A-117 open again", step=0.2)
    wait_for(big, "the outcome in the event log", "rhino world door A-117 open")


@pytest.mark.parametrize("key,module", [("k", "sonar_server"), ("r", "pantilt_server")])
def test_a_module_killed_or_restarted_from_the_console_comes_back_with_a_new_pid(courier, big, key, module):
    sup = Supervisor(run_dir())
    old = sup.process(module)["pid"]
    act(big, key, "which module", module)
    wait_until(lambda: sup.process(module)["pid"] not in (0, old), 30, f"{module} with a new pid", step=0.2)
    wait_until(lambda: courier.modules()[module]["state"] == "up", 30, f"the HLI to see {module} up")
    assert courier.modules()[module]["restarts"] >= 1


def test_a_recording_is_replayed_with_a_time_slider_and_no_actions(tmp_path):
    rec = McapRecorder(tmp_path / "run.mcap")
    rec.write(topics.MAP.key, encode(MapDescription(**SatdMap.load().to_dict())), 0.0, 0.0)
    for i in range(300):
        estimate = PoseEstimate(i / 2, 3.0 + i / 15, 10.6, 0.0, [], 0.1, 1, 1000, [], True)
        rec.write(topics.POSE.key, encode(estimate), i / 2, i / 2)
    rec.write(topics.SRC_TRACE.key, encode(SrcEvent(60.0, 0.0, "pickup", {"request": "r1"})), 60.0, 60.0)
    rec.finish()
    pane = Pane([*CONSOLE, "--replay", str(tmp_path / "run.mcap")], *SIZES[0])
    try:
        first = wait_for(pane, "the slider and the map", "149.5 s", "a-wing", "A-111")
        assert all(room in "\n".join(map_box(first)) for room in ROOMS) and "kill" not in first
        pane.keys("space")  # pause, then step: the slider says where
        at = slider_at(wait_for(pane, "the pause", "paused"))
        pane.keys("Right")
        wait_until(lambda: slider_at(pane.capture()) == at + 5, 10, "5 s further")
        pane.keys("S-Right", "S-Right")  # 120 s on: past the pickup
        wait_for(pane, "the event of t=60", "pickup")
        pane.keys("q")
        wait_until(lambda: not pane.alive(), 10, "q to close the console")
    finally:
        pane.close()
