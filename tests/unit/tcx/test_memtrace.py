"""A traced process answers SIGUSR2 with where its memory grew; an untraced one is left alone."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[3]
CHILD = """
import os, signal, sys
from pathlib import Path
from tcx.memtrace import install
traced = install("planner", Path(sys.argv[1]))
print(traced, flush=True)
if traced:
    os.kill(os.getpid(), signal.SIGUSR2)  # the baseline
    hoard = [bytearray(1000) for _ in range(3000)]  # ~3 MB that stay
    os.kill(os.getpid(), signal.SIGUSR2)
"""


def run(tmp_path: Path, wanted: str) -> str:
    env = {**os.environ, "RHINO_TRACEMALLOC": wanted, "PYTHONPATH": str(ROOT)}
    child = tmp_path / "child.py"
    child.write_text(CHILD)
    out = subprocess.run(
        [sys.executable, str(child), str(tmp_path)], env=env, capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_a_traced_module_reports_the_site_its_memory_grew_at(tmp_path: Path) -> None:
    assert run(tmp_path, "colli, planner") == "True"
    report = (tmp_path / "memory" / "planner.txt").read_text()
    assert "baseline taken" in report
    growth = report.split("growth since the baseline: ")[1]
    assert float(growth.split(" MB")[0]) > 2.5
    first_site = growth.split("\n", 2)[1:]
    assert "hoard = [bytearray(1000)" in "\n".join(first_site)


def test_a_module_not_named_is_not_traced(tmp_path: Path) -> None:
    assert run(tmp_path, "colli") == "False"
    assert not (tmp_path / "memory").exists()
