"""Running a campaign on dask.distributed: a LocalCluster of worker processes by default, or
the scheduler of an existing cluster.

Each run is one task (`runs.run_one`), one thread per worker process, so `--workers N` runs N
whole systems at once. Results are appended to a JSON-lines file as runs end (fsync'd: a
campaign stopped half-way keeps what it has), `resume` skips the runs already in it. A worker
that dies mid-run (killed, out of memory) makes that run a result with its error: the
scheduler is told to give up on a task at the first worker it kills (`allowed-failures` 0)
rather than run a possibly poisonous run again elsewhere, and only as many runs as there are
worker threads are handed to dask at a time (a queued run would die with the worker too).
Ctrl-C cancels what is left, closes
the cluster, and stops any system a run left behind.
"""

from __future__ import annotations

import json
import logging
import os
import subprocess
import sys
import time
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from rhino_cli.campaign.runs import FALLBACK_ROOT, RunSpec, free_port, run_one
from rhino_cli.paths import ROOT


def done_ids(out: Path) -> set[str]:
    """The ids of the runs already in a results file (a torn last line is ignored)."""
    ids: set[str] = set()
    if not out.exists():
        return ids
    for line in out.read_text().splitlines():
        try:
            ids.add(json.loads(line)["id"])
        except (json.JSONDecodeError, KeyError, TypeError):
            continue
    return ids


def append(out: Path, result: dict[str, Any]) -> None:
    with out.open("a") as fh:
        fh.write(json.dumps(result) + "\n")
        fh.flush()
        os.fsync(fh.fileno())


def _cluster(workers: int, scheduler: str | None) -> tuple[Any, Any]:
    import dask
    from dask.distributed import Client, LocalCluster

    dask.config.set({"distributed.scheduler.allowed-failures": 0})
    if scheduler:
        return None, Client(scheduler, timeout="20s")
    cluster = LocalCluster(
        n_workers=workers,
        threads_per_worker=1,  # one whole system per worker process
        processes=True,
        dashboard_address=None,
        silence_logs=logging.ERROR,
        env={"PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))},
    )
    return cluster, Client(cluster)


def sweep(root: Path) -> int:
    """Stop every system a run under `root` left running (after a Ctrl-C); how many were stopped."""
    stopped = 0
    for run_dir in root.glob("*/run"):
        if not (run_dir / "supervisor.sock").exists() and not any((run_dir / "pids").glob("*.pid")):
            continue
        env = {**os.environ, "RHINO_RUN_DIR": str(run_dir), "RHINO_ROUTER": f"tcp/127.0.0.1:{free_port()}"}
        subprocess.run(
            [sys.executable, "-m", "rhino_cli.main", "down"],
            cwd=ROOT,
            env=env,
            capture_output=True,
            timeout=60,
        )
        stopped += 1
    return stopped


def execute(
    specs: Iterable[RunSpec],
    out: Path,
    workers: int = 2,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run `specs` on dask; append each result to `out` as it ends; return the results."""
    from dask.distributed import as_completed

    to_run = list(specs)
    results: list[dict[str, Any]] = []
    if not to_run:
        return results
    cluster, client = _cluster(workers, scheduler)
    futures: dict[Any, RunSpec] = {}
    waiting = iter(to_run)
    done = as_completed()

    def fill() -> None:
        """Keep one run per worker thread in flight, no more: a run waits here, not queued on
        a worker, so a worker that dies takes down only the run it was running."""
        slots = max(1, sum(client.nthreads().values()))
        while sum(not f.done() for f in futures) < slots:
            spec = next(waiting, None)
            if spec is None:
                return
            key = f"rhino-run-{spec.id}-{time.time_ns()}"
            fut = client.submit(run_one, spec.as_dict(), key=key, pure=False)
            futures[fut] = spec
            done.add(fut)

    try:
        fill()
        for fut in done:
            spec = futures[fut]
            try:
                result = fut.result()
            except Exception as exc:  # the worker died under the run (KilledWorker) or dask failed
                result = {
                    "id": spec.id,
                    "scenario": spec.scenario,
                    "variant": spec.variant,
                    "seed": spec.seed,
                    "project": spec.project,
                    "ok": False,
                    "error": f"the worker running it was lost: {type(exc).__name__}: {exc}",
                }
            append(out, result)
            results.append(result)
            if on_result is not None:
                on_result(result)
            fill()
    finally:
        for fut in futures:
            fut.cancel()
        client.close(timeout=10)
        if cluster is not None:
            cluster.close(timeout=20)
        for root in {Path(s.root) for s in to_run if s.root} | {FALLBACK_ROOT}:
            sweep(root)
    return results
