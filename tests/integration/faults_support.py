"""A courier system under fault injection, for the fault, chaos and console tests.

`CourierRun` starts the whole system on a scenario (`rhino up --scenario`), lets `rhino run`'s
harness play the people (it hands the SRC the scenario's requests when they fall due), and
records what the tests judge: the SRC's trace as it is published (it outlives an SRC restart,
which the SRC's own trace service does not), the world's ground truth, the HLI's module states.
`rhino chaos` runs as a real subprocess next to it; `Pane` runs a command (the console) in a
detached tmux session, the terminal it draws on and the keyboard it is typed at.
"""

from __future__ import annotations

import itertools
import json
import os
import re
import signal
import subprocess
import sys
import threading
from collections import Counter
from pathlib import Path
from typing import Any

from maps.satd import SatdMap
from rhino_cli.run import Harness
from tcx import keys, topics
from tcx.config import run_dir
from tcx.messages import SrcEvent
from tcx.schema import plain
from tcx.supervisor import Supervisor
from tests.support import ROOT, BusThread, rhino, wait_until
from world.scenario import load_scenario


class CourierRun:
    def __init__(self, scenario: str | Path, speed: float) -> None:
        self.scenario = load_scenario(str(scenario), SatdMap.load())
        up = rhino("up", "--scenario", str(scenario), "--speed", str(speed), "--timeout", "60", timeout=120)
        if up.returncode != 0:
            rhino("down")
            raise AssertionError(f"rhino up failed:\n{up.stderr[-3000:]}")
        self.tb = BusThread("fault-test")
        self.bus = self.tb.bus
        self.lock = threading.Lock()
        self.trace: list[SrcEvent] = []
        self.bus.subscribe(keys.data("src_agent", "trace"), SrcEvent, self._on_trace)
        try:
            wait_until(self._all_up, 60, "the HLI to report every module up", step=0.2)
            self.harness = Harness(self.scenario, self.tb)
        except BaseException:  # no fixture tears down what a failed set-up started
            self.close()
            raise

    def _on_trace(self, ev: SrcEvent, _key: str) -> None:
        with self.lock:
            self.trace.append(ev)

    def modules(self) -> dict[str, Any]:
        return plain(self.bus.last(topics.MODULES, timeout=2.0).modules)

    def _all_up(self) -> bool:
        """Every module supervisord runs is up in the HLI's eyes (the recorder, which only
        `--record` starts, stays `unknown` to the HLI without a recording)."""
        try:
            running = {p["name"] for p in Supervisor(run_dir()).processes() if p["statename"] == "RUNNING"}
            states = self.modules()
        except Exception:  # not latched yet, supervisord not answering yet
            return False
        return all(m["state"] == "up" for name, m in states.items() if name in running)

    def events(self, kind: str) -> list[SrcEvent]:
        with self.lock:
            return [e for e in self.trace if e.kind == kind]

    def delivered(self) -> Counter:
        """`deliver` events per request id."""
        return Counter(e.data.get("request") for e in self.events("deliver"))

    def wait_delivered(self, n: int, wall: float) -> None:
        """Until n requests are delivered and the robot parked after the last delivery."""

        def done() -> bool:
            with self.lock:
                kinds = [e.kind for e in self.trace]
            return (
                len(self.delivered()) >= n
                and "parked" in kinds[max(i for i, k in enumerate(kinds) if k == "deliver") :]
            )

        try:
            wait_until(done, wall, f"{n} deliveries and the robot parked", step=0.5)
        except AssertionError as exc:
            raise AssertionError(f"{exc}\n{self.story()}") from None

    def story(self) -> str:
        """What happened, for a failing test: the world's ground truth (speech heard, items moved,
        collisions, with the robot's true pose) and the SRC's navigation and failure events."""
        with self.lock:
            trace = [
                f"  src t={e.t:7.1f} {e.kind} {json.dumps(e.data)[:150]}"
                for e in self.trace
                if e.kind
                in (
                    "nav-start",
                    "nav-end",
                    "failure",
                    "relocalize-start",
                    "relocalize-end",
                    "pickup",
                    "deliver",
                )
            ]
        world = [
            f"  world t={e['t']:7.1f} {e['kind']} {e.get('robot_room')} {e.get('robot_pose')} "
            f"{e.get('person') or e.get('item') or e.get('object') or ''}"
            for e in self.harness.world_log
        ]
        return "\n".join(["world ground truth:", *world, "SRC trace:", *trace[-40:]])

    def item_arrivals(self, goal: dict[str, str]) -> Counter:
        """How often each item arrived at its destination (`goal`: item -> furniture) in the ground truth."""
        arrivals: Counter = Counter()
        last: dict[str, str] = {}
        for snap in self.harness.truth_log:
            for item, at in snap["items"].items():
                if at != last.get(item) and at == goal.get(item):
                    arrivals[item] += 1
                last[item] = at
        return arrivals

    def close(self) -> None:
        self.tb.close()
        rhino("down", timeout=60)


def start_chaos(*args: str) -> subprocess.Popen:
    """`rhino chaos ... --json` against the running system."""
    return subprocess.Popen(
        [sys.executable, "-m", "rhino_cli.main", "chaos", *args, "--json"],
        cwd=ROOT,
        env=dict(os.environ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def stop_chaos(proc: subprocess.Popen, timeout: float = 120.0) -> dict[str, Any]:
    """Its summary once it has ended by itself (count or duration reached, last victim back);
    Ctrl-C after `timeout`."""
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=30)
    assert proc.returncode == 0, err[-3000:]
    summary = json.loads(out)
    summary["stderr"] = err
    return summary


class Pane:
    """A detached tmux session of its own (private server socket) running one command."""

    _made = itertools.count()

    def __init__(self, command: list[str], width: int = 80, height: int = 24) -> None:
        self.socket = f"rhino-test-{os.getpid()}-{next(Pane._made)}"
        self.tmux(
            "new-session",
            "-d",
            "-s",
            "console",
            "-x",
            str(width),
            "-y",
            str(height),
            "-c",
            str(ROOT),
            # the size is the pane's: a COLUMNS or LINES that reached the tmux server (ncurses in
            # the test process exports them) would pin the command's idea of it at 80×24
            " ".join(["env", "-u", "COLUMNS", "-u", "LINES", *command]),
        )

    def tmux(self, *args: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            ["tmux", "-L", self.socket, *args], cwd=ROOT, capture_output=True, text=True, timeout=10
        )

    def capture(self) -> str:
        return self.tmux("capture-pane", "-p", "-t", "console").stdout

    def keys(self, *keys: str, literal: bool = False) -> None:
        """Type `keys` (tmux key names, or with `literal` the text as it is)."""
        self.tmux("send-keys", "-t", "console", *(["-l"] if literal else []), *keys)

    def pid(self) -> int:
        """The process the pane runs (the command itself: the shell execs it)."""
        return int(self.tmux("display-message", "-p", "-t", "console", "#{pane_pid}").stdout)

    def alive(self) -> bool:
        return self.tmux("has-session", "-t", "console").returncode == 0

    def close(self) -> None:
        self.tmux("kill-server")


def robot_x(screen: str) -> float | None:
    m = re.search(r"ROBOT-X (-?\d+(?:\.\d+)?)", screen)
    return float(m.group(1)) if m else None
