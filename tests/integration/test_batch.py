"""`rhino batch` on a real dask cluster: two tiny scenarios, each a whole isolated system, at once."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rhino_cli.campaign import summary
from rhino_cli.campaign.executor import execute
from rhino_cli.campaign.runs import RunSpec

TINY = """name: {name}
speed: 20
clock: "12:00"
seed: 1
robot:
  pose: [24.0, 6.0, 90]
end:
  max_time: 8
  when: idle
"""


@pytest.mark.slow  # two whole systems at once: 39 s of the 12-minute CI budget
def test_two_isolated_runs_at_once_on_an_in_process_local_cluster(tmp_path: Path):
    from dask.distributed import LocalCluster

    specs = [
        RunSpec(scenario=name, text=TINY.format(name=name), seed=3, timeout=240, root=str(tmp_path / "runs"))
        for name in ("tiny-a", "tiny-b")
    ]
    out = tmp_path / "results.jsonl"
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=None) as cluster:
        results = execute(specs, out, scheduler=cluster.scheduler_address)
    assert sorted(r["id"] for r in results) == ["tiny-a/default/seed-3", "tiny-b/default/seed-3"]
    assert all(r["ok"] for r in results), [(r["id"], r.get("error"), r.get("stderr")) for r in results]
    assert all(r["end"] == "max-time" and r["sim_time"] >= 8 for r in results)
    # concurrently: each started before the other ended
    (a, b) = sorted(results, key=lambda r: r["started"])
    assert b["started"] < a["started"] + a["batch_wall"]
    # streamed to the file, one line a run; a finished run leaves no run directory behind
    lines = [json.loads(line) for line in out.read_text().splitlines()]
    assert sorted(r["id"] for r in lines) == sorted(r["id"] for r in results)
    assert not any((tmp_path / "runs").glob("*/run/supervisor.sock"))
    (group,) = summary.groups(lines, by="variant")
    assert group.runs == 2 and group.failed == 0 and len(group.durations) == 2
