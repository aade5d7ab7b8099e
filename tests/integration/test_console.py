"""The operator console in a real terminal: `rhino console` in an 80×24 tmux pane next to a running courier.

tmux is the terminal (a pseudo-terminal the console draws on, with keys sent to it); the pane
is captured as text and must show the fluents, the plan and the map, and they must change
while the robot delivers Fig. 1.3 (a).
"""

from __future__ import annotations

import shutil
import sys
import time

import pytest

from tests.integration.faults_support import CourierRun, Pane, robot_x
from tests.support import ROOT, wait_until

pytestmark = pytest.mark.skipif(
    shutil.which("tmux") is None, reason="needs tmux (apt-get install tmux; see README)"
)
ARROWS = "→↗↑↖←↙↓↘"


def map_rows(screen: str) -> list[str]:
    return [line[:42] for line in screen.splitlines()[1:12]]


def plan_pane(screen: str) -> str:
    """The text inside the plan pane (bottom left)."""
    lines = screen.splitlines()
    top = next(i for i, line in enumerate(lines) if "plan" in line and "running tasks" in line)
    return "\n".join(line[1:39] for line in lines[top + 1 :])


def shows_everything(screen: str) -> bool:
    return (
        all(word in screen for word in ("A-wing", "fluents", "running tasks", "modules"))
        and robot_x(screen) is not None
        and any(a in "".join(map_rows(screen)) for a in ARROWS)
        and ("▶ (" in plan_pane(screen) or "ACTIVE-PRIMARIES" in screen)
    )


@pytest.fixture()
def courier():
    run = CourierRun(ROOT / "scenarios" / "fig-1-3-a.yaml", speed=20)
    yield run
    run.close()


def test_the_console_shows_fluents_plan_and_map_and_follows_the_robot(courier):
    pane = Pane([sys.executable, "-m", "rhino_cli.main", "console"])
    try:
        screens = [""]
        try:
            first = wait_until(
                lambda: shows_everything(screens.append(pane.capture()) or screens[-1]) and screens[-1],
                30,
                "the console to show every pane",
                step=0.5,
            )
        except AssertionError as exc:
            raise AssertionError(f"{exc}; the pane showed:\n{screens[-1]}") from None
        lines = first.splitlines()
        assert len(lines) <= 24 and all(len(line) <= 80 for line in lines)
        assert "·" in "".join(map_rows(first))  # walls
        seen = [first]
        t0 = time.monotonic()
        while time.monotonic() - t0 < 60 and not courier.events("deliver"):
            time.sleep(1.0)
            seen.append(pane.capture())
        assert courier.events("deliver"), "no delivery while watching"
        assert any("o" in "".join(map_rows(s)) for s in seen)  # doors the robot has seen open
        xs = {robot_x(s) for s in seen} - {None}
        assert len(xs) >= 3, xs  # ROBOT-X follows the robot
        assert len({tuple(map_rows(s)) for s in seen}) >= 3  # the robot moves across the map pane
        plans = {plan_pane(s) for s in seen}
        assert len(plans) >= 2, plans  # the running tasks change as the robot goes, picks up and delivers
        print("\n".join(seen[len(seen) // 2].splitlines()))  # what the operator saw half-way
        assert pane.alive()
        pane.tmux("send-keys", "-t", "console", "q")
        wait_until(lambda: not pane.alive(), 10, "q to close the console")
    finally:
        pane.close()
