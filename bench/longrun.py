"""A long run of the whole system with `rhino chaos` beside it, and what its processes' memory did:
shared by the museum day (bench/museum_day.py) and the courier's soak (bench/soak.py).

`run_with_chaos` starts `rhino run SCENARIO --json` in the current (isolated) environment, starts
`rhino chaos --rate R` once the system is up (its messages in a log beside the run directory),
echoes the run's lines that `echo` picks, and returns the run's result, the chaos summary and
the run's stderr; a `Sampler` (bench/system.py) beside it reads every supervised process's RSS.
"""

from __future__ import annotations

import json
import signal
import statistics
import subprocess
import sys
import threading
from collections.abc import Callable
from pathlib import Path
from typing import Any

from navsystem import rhino
from system import Sampler, Usage

ROOT = Path(__file__).resolve().parent.parent


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def long_run(
    scn: dict[str, Any], what: str, kills_per_hour: float, echo: Callable[[str], bool]
) -> tuple[dict[str, Any], dict[str, Any], Sampler, float]:
    """Run scenario `scn` (written beside an isolated run directory) with chaos and the sampler:
    the result, the chaos summary, the sampler and the wall time. SIGTERM stops it cleanly."""
    import signal as _signal
    import time

    import yaml
    from system import isolate

    _signal.signal(_signal.SIGTERM, lambda *_: sys.exit(143))  # run_with_chaos then stops the run
    run_dir = isolate()
    path = run_dir.parent / f"{run_dir.name}-{what}.yaml"
    path.write_text(yaml.safe_dump(scn, sort_keys=False))
    say(f"{what}: {len(scn['events'])} requests, run dir {run_dir}")
    sampler = Sampler(run_dir, period=5.0)
    t0 = time.monotonic()
    result, killed = run_with_chaos(path, kills_per_hour, run_dir, echo, sampler)
    return result, killed, sampler, time.monotonic() - t0


def run_with_chaos(
    scenario: Path,
    kills_per_hour: float,
    run_dir: Path,
    echo: Callable[[str], bool],
    sampler: Sampler,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The run's result and the chaos summary; everything of the run is stopped at the end, also
    on Ctrl-C. Raises SystemExit if the run gave no result (its last stderr lines printed)."""
    sampler.start()
    run = subprocess.Popen(
        [sys.executable, "-m", "rhino_cli.main", "run", str(scenario), "--json"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        out, killed, lines = _watch(run, kills_per_hour, run_dir.parent / f"{run_dir.name}-chaos.log", echo)
    finally:  # nothing of the run may outlive the bench
        if run.poll() is None:
            run.terminate()
            run.wait(timeout=60)
        sampler.stop()
        rhino("down")
    try:
        return json.loads(out), killed
    except json.JSONDecodeError:
        say("".join(lines[-40:]))
        raise SystemExit("the run gave no result") from None


def _watch(
    run: subprocess.Popen[str], kills_per_hour: float, chaos_log: Path, echo: Callable[[str], bool]
) -> tuple[str, dict[str, Any], list[str]]:
    assert run.stderr is not None and run.stdout is not None
    stdout = run.stdout
    chunks: list[str] = []
    reader = threading.Thread(target=lambda: chunks.extend(stdout), daemon=True)  # a full pipe would
    reader.start()  # block the run's final JSON while this reads its stderr
    chaos: subprocess.Popen[str] | None = None
    lines: list[str] = []
    for line in run.stderr:
        lines.append(line)
        if chaos is None and "rhino is up" in line and kills_per_hour > 0:
            rate = kills_per_hour / 60.0
            with open(chaos_log, "w") as log:
                chaos = subprocess.Popen(
                    [sys.executable, "-m", "rhino_cli.main", "chaos", "--rate", f"{rate:.6f}", "--json"],
                    cwd=ROOT,
                    stdout=subprocess.PIPE,
                    stderr=log,
                    text=True,
                )
        if "fault injection" in line or "end:" in line or echo(line):
            say(line.rstrip())
    run.wait()
    reader.join(timeout=30)
    out = "".join(chunks)
    killed: dict[str, Any] = {}
    if chaos is not None:
        if chaos.poll() is None:
            chaos.send_signal(signal.SIGINT)
        try:
            killed = json.loads(chaos.communicate(timeout=60)[0] or "{}")
        except (json.JSONDecodeError, subprocess.TimeoutExpired):
            chaos.kill()
            killed = {"error": f"rhino chaos gave no summary (exit {chaos.returncode}; see {chaos_log})"}
    return out, killed, lines


def _long_lived(usage: dict[str, Usage]) -> list[tuple[str, list[tuple[float, int]]]]:
    """(program, RSS series) of every process that lived at least half the run (>= 20 samples)."""
    series = [(name, s) for name, u in usage.items() for s in u.rss_series.values() if s]
    if not series:
        return []
    run = max(s[-1][0] for _, s in series) - min(s[0][0] for _, s in series)
    return [(n, s) for n, s in series if s[-1][0] - s[0][0] >= 0.5 * run and len(s) >= 20]


def rss_growth(usage: dict[str, Usage]) -> dict[str, dict[str, float]]:
    """Per program: RSS (MB) at the end of the first tenth of each long-lived process's life and
    at its end, and the growth; processes that lived less than half the run are left out."""
    out: dict[str, dict[str, float]] = {}
    for name, s in _long_lived(usage):
        life = s[-1][0] - s[0][0]
        tenth = s[0][0] + 0.1 * life
        early = [r for t, r in s if tenth - 0.05 * life <= t <= tenth + 0.05 * life]
        late = [r for t, r in s if t >= s[-1][0] - 0.05 * life]
        first, last = statistics.median(early), statistics.median(late)
        out[name] = {
            "rss_mb": round(last / 2**20, 1),
            "from_mb": round(first / 2**20, 1),
            "growth": round(last / first - 1.0, 3),
        }
    return out


def rss_slopes(usage: dict[str, Usage], sim_per_wall: float) -> dict[str, dict[str, float]]:
    """Per program: the least-squares slope of each long-lived process's RSS after its first tenth
    (start-up), in MB per sim hour (`sim_per_wall`: the run's achieved speed); the steepest if a
    program had several such processes."""
    out: dict[str, dict[str, float]] = {}
    for name, s in _long_lived(usage):
        life = s[-1][0] - s[0][0]
        pts = [(t, r / 2**20) for t, r in s if t >= s[0][0] + 0.1 * life]
        slope = statistics.linear_regression([t for t, _ in pts], [r for _, r in pts]).slope
        per_sim_hour = slope * 3600.0 / max(sim_per_wall, 1e-9)
        if name not in out or per_sim_hour > out[name]["mb_per_sim_hour"]:
            out[name] = {"rss_mb": round(pts[-1][1], 1), "mb_per_sim_hour": round(per_sim_hour, 3)}
    return out
