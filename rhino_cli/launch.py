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

from modules.registry import BY_NAME, HOST_OF, HOSTED, INFRA, ROBOT, STATION
from rhino_cli import paths
from rhino_cli.client import BusClient
from tcx import certs, keys, secure_run, topics
from tcx.keeper import await_modules, expected_modules
from tcx.messages import Status
from tcx.params import DEFAULT_MAP, MAIL_DOMAIN_ENV, MAP_ENV, ROBOT_MAILBOX_ENV
from tcx.process import live_pids, pid_alive
from tcx.supervisor import Supervisor, SupervisorDown

FRESH_START = ("src_agent.journal*", "src_agent.trace*", "world.checkpoint", "hli.configs.json")


# The bus sessions of the tools that run a system rather than watch it, by their names: under
# `rhino up --secure` they take the station's role (they set the start pose, unpause the world,
# play a scenario's events); every other tool is an operator (`tcx.secure_run`).
TOOL_ROLES = {
    "keeper": ROBOT,
    "rhino-up": STATION,
    "rhino-run": STATION,
    "rhino-chaos": STATION,
    "rhino-learn": STATION,
    "rhino-replay": STATION,
}

MAX_SOCKET_PATH = 107  # bytes of a unix socket's path (AF_UNIX), the terminating NUL aside


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def up(
    speed: float | None,
    scenario: str | None,
    seed: int | None,
    inproc: bool,
    timeout: float = 20.0,
    map_name: str | None = None,
    secure: bool = False,
) -> int:
    """Start the system. The map (`map_name`, `rhino up --map`) is the scenario's when none is
    given, else the A-wing; every program gets it as `RHINO_MAP` (`tcx.params.MAP`). `secure`:
    on the authenticated, authorised bus (`tcx.secure_run`; its certificates checked first)."""
    run = paths.run_dir()
    if len(str(run / "supervisor.sock")) > MAX_SOCKET_PATH:
        _say(f"rhino up: run directory path too long for supervisord's socket: {run} (set RHINO_RUN_DIR)")
        return 2
    sup = Supervisor(run)
    deadline = time.monotonic() + 10.0
    while sup.state() == "SHUTDOWN" and time.monotonic() < deadline:
        time.sleep(0.1)  # an earlier `rhino down` is still finishing
    if sup.state() is not None:
        _say("rhino is already up (run `rhino down` first)")
        return 1
    left = live_pids(run)
    if left:
        _say(
            "processes of an earlier run are still running: "
            + ", ".join(f"{name} (pid {pid})" for name, pid in sorted(left.items()))
            + "; run `rhino down` to stop them"
        )
        return 1
    try:
        chosen, start = select_map(map_name, scenario)
    except ValueError as exc:
        _say(f"rhino up: {exc}")
        return 2
    try:  # before anything is made: a certificate that cannot be used starts nothing
        router = _bus_of(run, secure)
    except certs.CertError as exc:
        _say(f"rhino up --secure: {exc}" + ("" if "rhino certs" in str(exc) else " (see `rhino certs show`)"))
        return 2
    run.mkdir(mode=0o700, parents=True, exist_ok=True)
    run.chmod(0o700)  # journal, trace, Maildirs and the supervisor socket are nobody else's business
    (run / "logs").mkdir(mode=0o700, exist_ok=True)
    for kept in FRESH_START:  # a new system starts with no requests, no history and a world from its scenario
        for path in run.glob(kept):
            path.unlink(missing_ok=True)
    env = dict(os.environ)
    env.update(
        {
            "RHINO_RUN": str(run),
            "RHINO_PYTHON": sys.executable,
            "RHINO_SPEED": "" if speed is None else str(speed),
            "RHINO_SCENARIO": str(Path(scenario).resolve()) if scenario else "",
            "RHINO_SEED": "" if seed is None else str(seed),
            "RHINO_CLOCK_OF_DAY": start.clock_of_day(0)[:5],
            MAP_ENV: chosen,
            "RHINO_SRC_ADAPTIVE": "false"
            if os.environ.get("RHINO_SRC_ADAPTIVE", "true").lower() in ("0", "false", "no")
            else "true",
            "RHINO_SRC_STRATEGIC": "false"
            if os.environ.get("RHINO_SRC_STRATEGIC", "true").lower() in ("0", "false", "no")
            else "true",
            "RHINO_SRC_PLANS": _plan_library(),
            "RHINO_SRC_ROLE": _src_role(chosen),
            **_mail_of(chosen),
            **_recording(),
            "RHINO_SPLIT": "false" if inproc else "true",
            "RHINO_INPROC": "true" if inproc else "false",
            "RHINO_SRC": "false"
            if inproc or os.environ.get("RHINO_SRC", "true").lower() in ("0", "false", "no")
            else "true",
            "PYTHONPATH": os.pathsep.join(filter(None, [str(paths.ROOT), os.environ.get("PYTHONPATH")])),
            "RHINO_ROUTER": router,
        }
    )
    t0 = time.monotonic()
    _say(
        f"starting supervisord ({'in-process modules' if inproc else 'one process per module'}"
        + (f"; secure bus on {router}" if secure else "")
        + ")"
    )
    env["RHINO_GENERATION"] = "1"
    with open(run / "logs" / "keeper.log", "ab") as log_file:
        keeper = subprocess.Popen(
            [sys.executable, "-m", "tcx.keeper", "modules.registry"],
            env=env,
            cwd=paths.ROOT,
            stdin=subprocess.DEVNULL,
            stdout=log_file,
            stderr=subprocess.STDOUT,
            start_new_session=True,  # it outlives this command and keeps supervisord running
        )
    while not sup.running():
        if keeper.poll() is not None or time.monotonic() - t0 > timeout:
            _say("supervisord did not come up; see the run directory's supervisord.log and logs/keeper.log")
            return 1
        time.sleep(0.05)
    expected = set(expected_modules(sup, HOSTED, INFRA)) | {"world"}
    if secure and not _await_port(router, t0 + timeout):
        _say(f"the secure router did not come up on {router}; see the run directory's logs/router.log")
        return 1
    with BusClient("rhino-up") as client:
        missing, dead = await_modules(sup, client.bus, expected, timeout - (time.monotonic() - t0))
        if missing:
            _say(
                f"not alive: {', '.join(sorted(missing))}" + (f"; exited: {', '.join(dead)}" if dead else "")
            )
            for name in sorted(set(dead) | (missing & {p["name"] for p in sup.processes()})):
                _say(f"--- last lines of {name}'s log:\n{_tail(run / 'logs' / f'{name}.log')}")
            return 1
        if "localization" in expected:
            _tell_start_pose(client.bus, start.robot.pose)
        client.bus.call(
            keys.srv("world", "pause"), {"paused": False}
        )  # sim time starts when everybody is there
    _say(f"rhino is up: {len(expected)} modules alive after {time.monotonic() - t0:.1f} s")
    return 0


def _bus_of(run: Path, secure: bool) -> str:
    """The router endpoint of the system starting in `run`. On the open bus, the configured one
    (a secure bus's files left by an earlier system are removed); `secure`: its TLS twin, with
    the secure bus's files written from the certificates (`CertError` if they cannot be used)."""
    from tcx.config import router_endpoint

    if not secure:
        secure_run.clear(run)
        return router_endpoint()
    where = certs.default_dir()
    if not (where / certs.CA_CERT).exists():
        raise certs.CertError(f"no certificates in {where}: run `rhino certs init` first")
    secure_run.write(run, where, router_endpoint(), {**HOST_OF, **TOOL_ROLES})
    return secure_run.tls_endpoint(router_endpoint())


def _await_port(endpoint: str, deadline: float) -> bool:
    """Whether a router listens on `endpoint` (tls/HOST:PORT) before `deadline` (monotonic): a
    client session fails to open when its router is not there yet, where a peer waits."""
    import socket

    host, _, port = endpoint.partition("/")[2].rpartition(":")
    while time.monotonic() < deadline:
        try:
            with socket.create_connection((host, int(port)), timeout=0.5):
                return True
        except OSError:
            time.sleep(0.1)
    return False


def select_map(map_name: str | None, scenario: str | None) -> tuple[str, Any]:
    """The map a system runs on and its scenario (the file's, or the map's default one:
    the robot at its start pose); ValueError with a one-line reason, before anything starts.

    `map_name` (`--map`) must be one of the maps folder's; a scenario runs on its own `map:`,
    and one for another map than `--map` names is an error (not a silent switch of maps).
    """
    from maps.satd import SatdMap, known_maps
    from world.scenario import ScenarioError, load_scenario, parse_scenario

    known = known_maps()
    if map_name is not None and map_name not in known:
        raise ValueError(f"no map {map_name!r} (known maps: {', '.join(known)})")
    if scenario:
        try:
            sc = load_scenario(scenario)  # on the map its `map:` names
        except (ScenarioError, OSError) as exc:
            raise ValueError(str(exc)) from None
        if map_name is not None and sc.map != map_name:
            raise ValueError(
                f"{scenario}: the scenario is for map {sc.map!r}, not {map_name!r} (--map);"
                " leave --map out to run the scenario's map"
            )
        return sc.map, sc
    chosen = map_name or DEFAULT_MAP
    return chosen, parse_scenario(f"name: default\nmap: {chosen}\n", "<default>", SatdMap.load(chosen))


def _mail_of(map_name: str) -> dict[str, str]:
    """The map's mail domain and the robot's mailbox, for the mail stub and the email server."""
    from maps.satd import SatdMap

    satd = SatdMap.load(map_name)
    return {MAIL_DOMAIN_ENV: satd.mail_domain, ROBOT_MAILBOX_ENV: satd.robot_mail.partition("@")[0]}


def _src_role(map_name: str) -> str:
    """The SRC's role: `RHINO_SRC_ROLE` when set, else the tour guide on a map with exhibits
    (the museum) and the office courier elsewhere."""
    from maps.satd import SatdMap

    role = os.environ.get("RHINO_SRC_ROLE", "").strip().lower()
    if role:
        return role
    return "guide" if SatdMap.load(map_name).exhibits else "courier"


def _tell_start_pose(bus: Any, pose: tuple[float, float, float]) -> None:
    """Tell the localization where the world put the robot: the scenario's start pose (or the map's)."""
    x, y, th = pose
    try:
        reply = bus.call(keys.srv("localization", "set_pose"), {"x": x, "y": y, "theta": th}, timeout=3.0)
        if not reply.ok:
            _say(f"localization did not take the start pose: {reply.error}")
    except Exception as exc:  # the system is up; the robot can still localize globally
        _say(f"could not tell localization the start pose: {exc}")


def _tail(path: Path, n: int = 12) -> str:
    try:
        return "\n".join(path.read_text(errors="replace").splitlines()[-n:])
    except OSError:
        return "(no log)"


def down(timeout: float = 10.0) -> int:
    """Stop everything: the keeper first (it must not start supervisord again), then modules (in
    parallel), then the world, then supervisord with the router; last, whatever the run
    directory's pid files still name (processes that outlived a killed supervisord).

    supervisord's own shutdown stops one process per second; signalling each tier at once
    and then shutting supervisord down takes about as long as the slowest module needs.
    """
    run = paths.run_dir()
    t0 = time.monotonic()
    left = live_pids(run)
    keeper = left.pop("keeper", None)
    if keeper is not None:
        _signal(keeper, signal.SIGTERM)
    sup = Supervisor(run)
    try:
        procs = [p for p in sup.processes() if p["pid"]]
    except SupervisorDown:
        procs = []
    try:
        sup_pid: int | None = int((run / "supervisord.pid").read_text().strip())
    except (OSError, ValueError):
        sup_pid = None
    if not procs and not left and keeper is None and not (sup_pid and pid_alive(sup_pid)):
        _say("rhino is not up")
        return 0
    try:  # the HLI first, through supervisord (which restarts it otherwise): it would restart the others
        sup.stop("hli", True)
    except Exception:  # not running, or supervisord is gone (XML-RPC faults)
        pass
    tiers = [  # the recorder last: the recording shows everybody stopping
        [p["pid"] for p in procs if p["name"] not in ("world", "router", "recorder")],
        [p["pid"] for p in procs if p["name"] == "world"],
        [p["pid"] for p in procs if p["name"] == "recorder"],
    ]
    for tier in tiers:
        _stop_all(tier)
    try:  # the router through supervisord too (it restarts it otherwise); its shutdown is then at once
        sup.stop("router", True)
    except Exception:  # not running, or supervisord is gone (XML-RPC faults)
        pass
    try:
        sup.shutdown()
    except SupervisorDown:
        if sup_pid and pid_alive(sup_pid):
            _signal(sup_pid, signal.SIGTERM)
    while time.monotonic() - t0 < timeout and sup_pid and pid_alive(sup_pid):
        time.sleep(0.02)
    if sup_pid and not pid_alive(sup_pid):
        sup.socket.unlink(missing_ok=True)  # left behind by a supervisord that was killed
    while keeper is not None and pid_alive(keeper) and time.monotonic() - t0 < timeout:
        time.sleep(0.02)  # it stops a generation that was still coming up, then exits
    orphans = live_pids(run)
    _stop_all(list(orphans.values()))
    pids = {p["pid"] for p in procs} | set(left.values()) | set(orphans.values()) | ({keeper} - {None})
    still = [pid for pid in pids | {keeper, sup_pid} - {None} if pid and pid_alive(pid)]
    _say(
        f"rhino is down ({len(pids)} processes stopped in {time.monotonic() - t0:.1f} s"
        + (f", {len(orphans)} of them orphans of an earlier supervisord" if orphans else "")
        + (f", {len(still)} still running" if still else "")
        + ")"
    )
    return 0 if not still else 1


def _stop_all(pids: list[int], grace: float = 3.0) -> None:
    """SIGTERM every process at once; SIGKILL those still there after `grace` s."""
    for pid in pids:
        _signal(pid, signal.SIGTERM)
    deadline = time.monotonic() + grace
    while time.monotonic() < deadline and any(pid_alive(p) for p in pids):
        time.sleep(0.02)
    for pid in pids:
        if pid_alive(pid):
            _signal(pid, signal.SIGKILL)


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
        client.bus.on(topics.STATUS, on_status)
        client.bus.watch_alive(lambda name, up: alive.add(name) if up else alive.discard(name))
        time.sleep(listen)
    inproc_pid = procs.get("inproc", {}).get("pid") or None
    names = [n for n in procs if n not in INFRA and not _switched_off(n, procs[n])] + (
        list(HOSTED) if inproc_pid else []
    )
    out: dict[str, Any] = {"up": True, "secure": secure_run.endpoint(paths.run_dir()), "modules": []}
    for name in dict.fromkeys(names):
        p = procs["inproc"] if inproc_pid and name in HOSTED else procs[name]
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
                "hosted": "inproc" if name in HOSTED and inproc_pid else "process",
                "host": HOST_OF.get(name, ROBOT),
            }
        )
    return out


def _switched_off(name: str, process: dict[str, Any]) -> bool:
    """A program started only on a switch (the recorder: `--record`) that this system did not start."""
    program = BY_NAME.get(name)
    return program is not None and program.switch is not None and process["statename"] == "STOPPED"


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
    bus = f"secure bus on {st['secure']}" if st.get("secure") else "open bus"
    table = Table(title=f"rhino modules ({bus})")
    widest = {  # never cut the names short in a narrow terminal; the figures give way first
        "module": max((len(m["name"]) for m in st["modules"]), default=6),
        "host": max((len(m["host"]) for m in st["modules"]), default=4),
    }
    for col in ("module", "host", "pid", "process", "alive", "state", "heartbeat", "lag ms", "malformed"):
        table.add_column(col, min_width=widest.get(col), no_wrap=col in widest)
    for m in st["modules"]:
        table.add_row(
            m["name"],
            m["host"],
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


def _plan_library() -> str:
    """The SRC's plan library of learned navigation plans: `RHINO_SRC_PLANS` (a path, or `none`
    for the default plans: `rhino run --no-learned`), else nav-plans.json in the data directory."""
    chosen = os.environ.get("RHINO_SRC_PLANS", "")
    if chosen.lower() == "none":
        return "none"
    return str(Path(chosen).resolve()) if chosen else str(paths.data_dir() / "nav-plans.json")


def _recording() -> dict[str, str]:
    """The recorder's switch and file: `RHINO_RECORD` (set by `--record`) names the recording's
    first part; an earlier recording of that name is replaced (its parts removed)."""
    chosen = os.environ.get("RHINO_RECORD", "")
    if not chosen:
        return {"RHINO_RECORD": "false", "RHINO_RECORD_FILE": ""}
    from modules.recorder.writer import parts_of

    path = Path(chosen).resolve()
    old = parts_of(path)
    if old:
        _say(f"replacing the recording {path} ({len(old)} part{'s' if len(old) > 1 else ''})")
        for part in old:
            part.unlink()
    return {"RHINO_RECORD": "true", "RHINO_RECORD_FILE": str(path)}


def kill(module: str, sig: str = "KILL") -> int:
    """Fault injection: send SIGKILL (or SIGSTOP/SIGCONT) to a module's process."""
    sup = Supervisor(paths.run_dir())
    try:
        info = sup.process(module)
    except SupervisorDown as exc:
        _say(str(exc))
        return 1
    except Exception:  # supervisord's BAD_NAME fault
        names = ", ".join(p["name"] for p in sup.processes())
        _say(f"no module {module!r}; modules: {names}")
        return 2
    if not info["pid"]:
        _say(f"{module} is not running ({info['statename']})")
        return 1
    os.kill(info["pid"], getattr(signal, f"SIG{sig}"))
    _say(f"sent SIG{sig} to {module} (pid {info['pid']})")
    return 0
