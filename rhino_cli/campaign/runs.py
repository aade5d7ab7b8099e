"""One run of a campaign: what it is (`RunSpec`) and how a worker carries it out (`run_one`).

A run is a whole `rhino run SCENARIO --json` on a system of its own — its own router port,
SMTP port, run directory and supervisord socket, picked on the worker that runs it — so runs
on one machine cannot hear each other. The scenario travels as text, so a worker on another
machine needs the project installed but not the scenario file. Whatever happens, the run ends
as a result: an `error` says what went wrong (the system did not start, a timeout, a crash),
and the run directory of a failed run is kept for its logs.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from rhino_cli.paths import ROOT

# the parts of `rhino run --json` a campaign keeps: all but the speed and seed it was given
KEPT = (
    *("ok", "error", "end", "sim_time", "wall_time", "achieved_speed", "requests", "mail_out"),
    *("robot", "modules", "items", "same_colour_letters_on_board", "harness_errors", "events", "world_log"),
    "tours",
)
# environment a variant may set (anything else is refused: a variant is not a shell)
# (RHINO_DATA_DIR: where the tour guide's travel-time table is learned and read, bench/tours.py)
VARIANT_ENV = (
    "RHINO_SRC_ADAPTIVE",
    "RHINO_SRC_STRATEGIC",
    "RHINO_SRC_PLANS",
    "RHINO_LOG_LEVEL",
    "RHINO_DATA_DIR",
)
FALLBACK_ROOT = Path(tempfile.gettempdir()) / "rhino-batch"
MAX_ROOT = 70  # characters: root/<seed>-xxxxxxxx/run/supervisor.sock then fits in a unix socket path


@dataclass(frozen=True)
class RunSpec:
    """One run: a scenario (its text), a seed, a variant of the controller, a speed."""

    scenario: str  # the scenario's name
    text: str  # the scenario file's text
    seed: int
    variant: str = "default"
    env: dict[str, str] = field(default_factory=dict)
    speed: float | None = None
    project: bool = False  # projection (the plans on the causal models) instead of the system
    chaos: float | None = None  # `rhino chaos --rate` beside the run (kills per sim minute)
    timeout: float = 1800.0  # wall s before the run is stopped and reported as timed out
    root: str | None = None  # where run directories go (None: the worker's temp directory)

    @property
    def id(self) -> str:
        tail = "/projected" if self.project else f"/chaos-{self.chaos:g}" if self.chaos else ""
        return f"{self.scenario}/{self.variant}/seed-{self.seed}{tail}"

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _die_with_parent() -> None:
    """In the child before exec: SIGTERM when the worker thread that started it dies, so a
    killed worker takes its run down with it (`rhino run` stops its system on SIGTERM)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None).prctl(1, int(signal.SIGTERM), 0, 0, 0)  # PR_SET_PDEATHSIG


def _rhino(*args: str) -> list[str]:
    return [sys.executable, "-m", "rhino_cli.main", *args]


def run_one(spec_dict: dict[str, Any]) -> dict[str, Any]:
    """Carry out one run on this machine; always returns its result (never raises)."""
    spec = RunSpec(**spec_dict)
    t0 = time.time()
    result: dict[str, Any] = {
        "id": spec.id,
        "scenario": spec.scenario,
        "variant": spec.variant,
        "seed": spec.seed,
        "project": spec.project,
        "host": socket.gethostname(),
        "started": round(t0, 3),
    }
    try:
        result.update(_project(spec) if spec.project else _system(spec))
    except Exception as exc:  # a result, whatever went wrong: the campaign must not lose the run
        result.update({"ok": False, "error": f"{type(exc).__name__}: {exc}"})
    result["batch_wall"] = round(time.time() - t0, 1)
    return result


def _system(spec: RunSpec) -> dict[str, Any]:
    base = Path(spec.root) if spec.root else FALLBACK_ROOT
    if len(str(base)) > MAX_ROOT:  # supervisord's unix socket path must stay short (AF_UNIX: 108 bytes)
        base = FALLBACK_ROOT
    base.mkdir(parents=True, exist_ok=True)
    run_dir = Path(tempfile.mkdtemp(prefix=f"{spec.seed}-", dir=base))
    (run_dir / "id").write_text(spec.id + "\n")
    scenario = run_dir / f"{spec.scenario}.yaml"
    scenario.write_text(spec.text)
    env = {
        **os.environ,
        **{k: v for k, v in spec.env.items() if k in VARIANT_ENV},
        "RHINO_ROUTER": f"tcp/127.0.0.1:{free_port()}",
        "RHINO_SMTP_PORT": str(free_port()),
        "RHINO_RUN_DIR": str(run_dir / "run"),
        "RHINO_LOG_LEVEL": spec.env.get("RHINO_LOG_LEVEL", os.environ.get("RHINO_LOG_LEVEL", "WARNING")),
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])),
    }
    args = ["run", str(scenario), "--json", "--seed", str(spec.seed)]
    if spec.speed:
        args += ["--speed", str(spec.speed)]
    out: dict[str, Any] = {}
    done = threading.Event()
    up = threading.Event()  # `rhino run` said "rhino is up": the system runs, sim time goes

    def supervise() -> None:
        # its own thread, alive as long as the child: PR_SET_PDEATHSIG fires when the thread
        # that forked the child ends, and a pool's threads may come and go
        try:
            proc = _spawn(args, env)
        except OSError as exc:
            out["spawn_error"] = str(exc)
            done.set()
            return
        readers = [
            _reader(proc.stdout, out.setdefault("stdout_lines", []), None),
            _reader(
                proc.stderr,
                out.setdefault("stderr_lines", []),
                lambda line: "rhino is up" in line and up.set(),
            ),
        ]
        try:
            proc.wait(timeout=spec.timeout)
        except subprocess.TimeoutExpired:
            proc.terminate()  # `rhino run` stops its system on SIGTERM
            try:
                proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
            out["timeout"] = True
        for r in readers:
            r.join(timeout=10)
        out["stdout"], out["stderr"] = "".join(out["stdout_lines"]), "".join(out["stderr_lines"])
        out["code"] = proc.returncode
        done.set()

    threading.Thread(target=supervise, name=f"run {spec.id}", daemon=True).start()
    chaos = _Chaos(spec, env, up, done) if spec.chaos else None
    done.wait()
    if chaos is not None:
        out["chaos"] = chaos.finish()
    # whatever the run left (a crash before its own `down`): stop it, and its orphans
    subprocess.run(_rhino("down"), cwd=ROOT, env=env, capture_output=True, timeout=60)
    res = _parse(out, spec)
    if res.get("ok"):
        shutil.rmtree(run_dir, ignore_errors=True)
    else:
        res["run_dir"] = str(run_dir)  # its logs tell why
    return res


def _spawn(args: list[str], env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen(
        _rhino(*args),
        cwd=ROOT,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=_die_with_parent,
    )


def _reader(stream: Any, lines: list[str], on_line: Callable[[str], Any] | None) -> threading.Thread:
    def read() -> None:
        for line in stream:
            lines.append(line)
            if on_line is not None:
                on_line(line)

    thread = threading.Thread(target=read, daemon=True)
    thread.start()
    return thread


class _Chaos:
    """`rhino chaos --json` beside a run, from the moment its system is up to the run's end."""

    def __init__(
        self, spec: RunSpec, env: dict[str, str], up: threading.Event, done: threading.Event
    ) -> None:
        self.spec, self.env, self.up, self.done = spec, env, up, done
        self.proc: subprocess.Popen[str] | None = None
        self.reader: threading.Thread | None = None
        self.lines: list[str] = []
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self.up.wait(0.5):
            if self.done.is_set():
                return
        args = ["chaos", "--rate", str(self.spec.chaos), "--seed", str(self.spec.seed), "--json"]
        proc = _spawn(args, self.env)
        self.reader = _reader(proc.stdout, self.lines, None)
        self.proc = proc
        self.proc.wait()  # until the system goes down or `finish` stops it

    def finish(self) -> dict[str, Any]:
        """Stop it (as Ctrl-C would) and return its summary: the kills and the recoveries."""
        if self.proc is None:
            self.thread.join(timeout=1)
            return {"error": "the system never came up: no chaos"}
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
        self.thread.join(timeout=30)
        if self.reader is not None:
            self.reader.join(timeout=5)
        try:
            return dict(json.loads("".join(self.lines)))
        except (json.JSONDecodeError, TypeError, ValueError):
            return {"error": f"rhino chaos gave no summary (exit {self.proc.returncode})"}


def _parse(out: dict[str, Any], spec: RunSpec) -> dict[str, Any]:
    if "spawn_error" in out:
        return {"ok": False, "error": f"could not start rhino run: {out['spawn_error']}"}
    stderr_tail = (out.get("stderr") or "")[-800:]
    if out.get("timeout"):
        return {"ok": False, "error": f"timed out after {spec.timeout:.0f} s wall", "stderr": stderr_tail}
    try:
        full = json.loads(out.get("stdout") or "")
    except json.JSONDecodeError:
        code = out.get("code")
        how = f"killed by signal {-code}" if isinstance(code, int) and code < 0 else f"exit code {code}"
        return {"ok": False, "error": f"rhino run crashed ({how}) before its result", "stderr": stderr_tail}
    res = {k: full.get(k) for k in KEPT if k in full}
    if "chaos" in out:
        res["chaos"] = out["chaos"]
    if not res.get("ok"):
        res["stderr"] = stderr_tail
    return res


def _project(spec: RunSpec) -> dict[str, Any]:
    """The scenario's requests through the real plans on the causal models (no processes)."""
    import yaml

    from src_agent.knowledge import MapKnowledge
    from src_agent.projection.random_scenarios import run_projected

    scn = yaml.safe_load(spec.text)
    scn.setdefault("people", [])
    scn.setdefault("items", [])
    scn["seed"] = spec.seed
    events = scn.get("events") or []
    # the projector plays timed events (requests, doors at a time); an event triggered by where
    # the robot is (`when: {robot_in: ...}`) has no time to put it at, and is left out
    scn["events"] = [e for e in events if "at" in e]
    skipped = len(events) - len(scn["events"])
    adaptive = spec.env.get("RHINO_SRC_ADAPTIVE", "true").lower() not in ("0", "false", "no")
    t0 = time.monotonic()
    figures = run_projected(scn, MapKnowledge.from_map_file(), adaptive)
    figures.pop("events", None)  # the projected trace is long; the figures are what is summarised
    return {
        "ok": True,
        "error": None,
        "projected": figures,
        "events_left_out": skipped,
        "wall_time": round(time.monotonic() - t0, 3),
    }
