"""`rhino up | down | status | kill`: the system's processes under supervisord."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any

from modules.hli.supervisor import Supervisor, SupervisorDown
from rhino_cli import paths
from rhino_cli.client import BusClient
from rhino_cli.registry import MODULES
from tcx import keys
from tcx.messages import Status
from tcx.process import pid_alive

INFRA = ("router", "inproc")  # supervisord programs that are not modules themselves


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def expected_modules(sup: Supervisor) -> list[str]:
    """Module names that should be alive: every started program, inproc expanded."""
    names: list[str] = []
    for p in sup.processes():
        if p["statename"] in ("STOPPED", "EXITED", "FATAL") and p["name"] == "inproc" and not p["pid"]:
            continue
        if p["name"] == "inproc":
            if p["statename"] in ("RUNNING", "STARTING"):
                names += list(MODULES)
        elif p["name"] not in INFRA and p["statename"] in (
            "RUNNING",
            "STARTING",
            "BACKOFF",
            "EXITED",
            "FATAL",
        ):
            names.append(p["name"])
    return names


def up(
    speed: float | None, scenario: str | None, seed: int | None, inproc: bool, timeout: float = 20.0
) -> int:
    run = paths.run_dir()
    sup = Supervisor(run)
    deadline = time.monotonic() + 10.0
    while sup.state() == "SHUTDOWN" and time.monotonic() < deadline:
        time.sleep(0.1)  # an earlier `rhino down` is still finishing
    if sup.state() is not None:
        _say("rhino is already up (run `rhino down` first)")
        return 1
    clock_of_day = "12:00"
    if scenario:
        from maps.satd import SatdMap
        from world.scenario import ScenarioError, load_scenario

        try:
            clock_of_day = load_scenario(scenario, SatdMap.load()).clock_of_day(0)[:5]
        except (ScenarioError, OSError) as exc:
            _say(f"rhino up: {exc}")
            return 2
    (run / "logs").mkdir(parents=True, exist_ok=True)
    for kept in (
        "src_agent.journal",
        "src_agent.trace",
    ):  # a new system starts with no requests and no history
        (run / kept).unlink(missing_ok=True)
    env = dict(os.environ)
    env.update(
        {
            "RHINO_RUN": str(run),
            "RHINO_PYTHON": sys.executable,
            "RHINO_SPEED": "" if speed is None else str(speed),
            "RHINO_SCENARIO": str(Path(scenario).resolve()) if scenario else "",
            "RHINO_SEED": "" if seed is None else str(seed),
            "RHINO_CLOCK_OF_DAY": clock_of_day,
            "RHINO_SRC_ADAPTIVE": "false"
            if os.environ.get("RHINO_SRC_ADAPTIVE", "true").lower() in ("0", "false", "no")
            else "true",
            "RHINO_SPLIT": "false" if inproc else "true",
            "RHINO_INPROC": "true" if inproc else "false",
            "RHINO_SRC": "false"
            if inproc or os.environ.get("RHINO_SRC", "true").lower() in ("0", "false", "no")
            else "true",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(paths.ROOT), os.environ.get("PYTHONPATH")])),
        }
    )
    t0 = time.monotonic()
    _say(f"starting supervisord ({'in-process modules' if inproc else 'one process per module'})")
    proc = subprocess.run(
        [sys.executable, "-m", "supervisor.supervisord", "-c", str(paths.SUPERVISORD_CONF)],
        env=env,
        cwd=paths.ROOT,
    )
    if proc.returncode != 0:
        _say("supervisord failed to start; see the run directory's supervisord.log")
        return 1
    while not sup.running():
        if time.monotonic() - t0 > timeout:
            _say("supervisord did not come up")
            return 1
        time.sleep(0.05)
    expected = set(expected_modules(sup)) | {"world"}
    with BusClient("rhino-up") as client:
        alive: set[str] = set()
        while True:
            alive = set(client.bus.alive_modules(0.3))
            missing = expected - alive
            if not missing:
                break
            dead = [p["name"] for p in sup.processes() if p["statename"] in ("EXITED", "FATAL", "BACKOFF")]
            if dead or time.monotonic() - t0 > timeout:
                _say(
                    f"not alive: {', '.join(sorted(missing))}"
                    + (f"; exited: {', '.join(dead)}" if dead else "")
                )
                for name in sorted(set(dead) | (missing & {p["name"] for p in sup.processes()})):
                    _say(f"--- last lines of {name}'s log:\n{_tail(run / 'logs' / f'{name}.log')}")
                return 1
            time.sleep(0.1)
        if "localization" in expected:
            _tell_start_pose(client.bus, scenario)
        client.bus.call(
            keys.srv("world", "pause"), {"paused": False}
        )  # sim time starts when everybody is there
    _say(f"rhino is up: {len(expected)} modules alive after {time.monotonic() - t0:.1f} s")
    return 0


def _tell_start_pose(bus: Any, scenario: str | None) -> None:
    """Tell the localization where the world put the robot: the scenario's start pose (or the default one)."""
    from maps.satd import SatdMap
    from world.scenario import load_scenario, parse_scenario

    satd = SatdMap.load()
    sc = load_scenario(scenario, satd) if scenario else parse_scenario("name: default\n", "<default>", satd)
    x, y, th = sc.robot.pose
    try:
        reply = bus.call(keys.srv("localization", "set_pose"), {"x": x, "y": y, "theta": th}, timeout=3.0)
        if not reply.ok:
            _say(f"localization did not take the start pose: {reply.error}")
    except Exception as exc:  # noqa: BLE001 - the system is up; the robot can still localize globally
        _say(f"could not tell localization the start pose: {exc}")


def _tail(path: Path, n: int = 12) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no log)"


def down(timeout: float = 10.0) -> int:
    """Stop everything: modules first (in parallel), then the world, then the router.

    supervisord's own shutdown stops one process per second; signalling each tier at once
    and then shutting supervisord down takes about as long as the slowest module needs.
    """
    run = paths.run_dir()
    sup = Supervisor(run)
    try:
        procs = [p for p in sup.processes() if p["pid"]]
        sup_pid = int((run / "supervisord.pid").read_text().strip())
    except SupervisorDown:
        _say("rhino is not up")
        return 0
    except (OSError, ValueError):
        sup_pid = None
    t0 = time.monotonic()
    tiers = [
        [p["pid"] for p in procs if p["name"] not in ("world", "router")],
        [p["pid"] for p in procs if p["name"] == "world"],
        [p["pid"] for p in procs if p["name"] == "router"],
    ]
    for tier in tiers:
        for pid in tier:
            _signal(pid, signal.SIGTERM)
        deadline = time.monotonic() + 3.0
        while time.monotonic() < deadline and any(pid_alive(p) for p in tier):
            time.sleep(0.02)
        for pid in tier:
            if pid_alive(pid):
                _signal(pid, signal.SIGKILL)
    try:
        sup.shutdown()
    except SupervisorDown:
        pass
    while time.monotonic() - t0 < timeout and ((sup_pid and pid_alive(sup_pid)) or sup.socket.exists()):
        time.sleep(0.02)
    left = [p["pid"] for p in procs if pid_alive(p["pid"])]
    _say(
        f"rhino is down ({len(procs)} processes stopped in {time.monotonic() - t0:.1f} s"
        + (f", {len(left)} still running" if left else "")
        + ")"
    )
    return 0 if not left else 1


def _signal(pid: int, sig: int) -> None:
    try:
        os.kill(pid, sig)
    except ProcessLookupError:
        pass


def collect_status(listen: float = 1.3) -> dict[str, Any]:
    """State of every module: supervisord's view, liveliness, and its last heartbeat."""
    sup = Supervisor(paths.run_dir())
    procs = {p["name"]: p for p in sup.processes()}
    beats: dict[str, Status] = {}
    lock = threading.Lock()
    with BusClient("rhino-status") as client:

        def on_status(msg: Status, _key: str) -> None:
            with lock:
                beats[msg.name] = msg

        alive: set[str] = set()
        client.bus.subscribe(keys.STATUS_ALL, Status, on_status)
        client.bus.watch_alive(lambda name, up: alive.add(name) if up else alive.discard(name))
        time.sleep(listen)
    inproc_pid = procs.get("inproc", {}).get("pid") or None
    names = [n for n in procs if n not in INFRA] + (list(MODULES) if inproc_pid else [])
    out: dict[str, Any] = {"up": True, "modules": []}
    for name in dict.fromkeys(names):
        p = procs["inproc"] if inproc_pid and name in MODULES else procs[name]
        beat = beats.get(name)
        out["modules"].append(
            {
                "name": name,
                "pid": (beat.pid if beat else p["pid"]) or None,
                "process": p["statename"],
                "alive": name in alive,
                "state": beat.state if beat else ("down" if name not in alive else "unknown"),
                "heartbeat_seq": beat.seq if beat else None,
                "lag": round(beat.lag, 4) if beat else None,
                "malformed": beat.malformed if beat else None,
                "host": "inproc" if name in MODULES and inproc_pid else "process",
            }
        )
    return out


def status(as_json: bool) -> int:
    try:
        st = collect_status()
    except SupervisorDown:
        st = {"up": False, "modules": []}
    if as_json:
        print(json.dumps(st, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    if not st["up"]:
        Console(stderr=True).print("rhino is not up")
        return 0
    table = Table(title="rhino modules")
    for col in ("module", "pid", "process", "alive", "state", "heartbeat", "lag ms", "malformed"):
        table.add_column(col)
    for m in st["modules"]:
        table.add_row(
            m["name"],
            str(m["pid"] or "-"),
            m["process"],
            "yes" if m["alive"] else "NO",
            m["state"],
            str(m["heartbeat_seq"] or "-"),
            "-" if m["lag"] is None else f"{m['lag'] * 1000:.1f}",
            str(m["malformed"] or 0),
        )
    Console().print(table)
    return 0


def kill(module: str, sig: str = "KILL") -> int:
    """Fault injection: send SIGKILL (or SIGSTOP/SIGCONT) to a module's process."""
    sup = Supervisor(paths.run_dir())
    try:
        info = sup.process(module)
    except SupervisorDown as exc:
        _say(str(exc))
        return 1
    except Exception:  # noqa: BLE001 - supervisord's BAD_NAME fault
        names = ", ".join(p["name"] for p in sup.processes())
        _say(f"no module {module!r}; modules: {names}")
        return 2
    if not info["pid"]:
        _say(f"{module} is not running ({info['statename']})")
        return 1
    os.kill(info["pid"], getattr(signal, f"SIG{sig}"))
    _say(f"sent SIG{sig} to {module} (pid {info['pid']})")
    return 0
