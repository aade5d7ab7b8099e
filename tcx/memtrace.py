"""Where a long-running process's memory goes, asked for while it runs.

A module named in `RHINO_TRACEMALLOC` (comma-separated module names, or `all`) traces its Python
allocations from start-up (`tracemalloc`, 12 frames; it runs about 1.5-3x slower). Each SIGUSR2
then appends to `<run dir>/memory/<name>.txt` the traced total and, from the second signal on,
the 25 allocation sites that grew most since the first: run a while to warm up, signal, run
long, signal again, and read what a leak's growth is made of. Untraced processes ignore the
variable and SIGUSR2 keeps its default meaning for them.
"""

from __future__ import annotations

import os
import signal
import time
import tracemalloc
from pathlib import Path

ENV = "RHINO_TRACEMALLOC"
FRAMES = 12
TOP = 25


def traced(name: str) -> bool:
    """Whether `RHINO_TRACEMALLOC` asks module `name` to trace its allocations."""
    wanted = {w.strip() for w in os.environ.get(ENV, "").split(",") if w.strip()}
    return "all" in wanted or name in wanted


def install(name: str, run: Path) -> bool:
    """Start tracing and answer SIGUSR2 with a report if `name` is traced; whether it is."""
    if not traced(name):
        return False
    tracemalloc.start(FRAMES)
    report = MemoryReport(run / "memory" / f"{name}.txt")
    signal.signal(signal.SIGUSR2, lambda *_: report.write())
    return True


class MemoryReport:
    """The first report fixes the baseline; every later one lists the growth since it."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.baseline: tracemalloc.Snapshot | None = None

    def write(self) -> None:
        snap = tracemalloc.take_snapshot().filter_traces(
            [tracemalloc.Filter(False, tracemalloc.__file__), tracemalloc.Filter(False, "<frozen *>")]
        )
        current, peak = tracemalloc.get_traced_memory()
        stamp = f"=== {time.strftime('%H:%M:%S')} pid {os.getpid()}"
        lines = [f"{stamp}: traced {current / 2**20:.1f} MB (peak {peak / 2**20:.1f})"]
        if self.baseline is None:
            self.baseline = snap
            lines.append("baseline taken; the next report lists the growth since now")
        else:
            stats = snap.compare_to(self.baseline, "traceback")
            grown = sum(st.size_diff for st in stats) / 2**20
            lines.append(f"growth since the baseline: {grown:+.2f} MB; the {TOP} sites that grew most:")
            for st in sorted(stats, key=lambda st: st.size_diff, reverse=True)[:TOP]:
                kib, now = st.size_diff / 1024, st.size / 1024
                lines.append(f"{kib:+.1f} KiB in {st.count_diff:+d} blocks (now {now:.1f} KiB):")
                frames = st.traceback.format(limit=FRAMES, most_recent_first=True)
                lines.extend(f"    {line}" for line in frames)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        with self.path.open("a") as fh:
            fh.write("\n".join(lines) + "\n")
