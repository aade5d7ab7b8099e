"""Courier benchmark: random scenarios, the SRC against a first-come-first-served baseline.

    .venv/bin/python bench/courier.py [--n 20] [--seed 0] [--mode projection|system]

`projection` runs the real plans and adaptors on the causal models on a virtual clock (seconds
for all scenarios); `system` writes each scenario to a file and runs it with `rhino run --json`
on the whole distributed system (about two minutes of wall time per run at speed 20). Both
print, per controller, the success rate, mean tour time and the safety figures (items at a
wrong place, requests left pending, same-coloured letters on board, collisions).
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from src_agent.knowledge import MapKnowledge  # noqa: E402
from src_agent.projection.random_scenarios import random_scenario, run_projected  # noqa: E402


def run_system(scn: dict, adaptive: bool, tmp: Path) -> dict:
    path = tmp / f"{scn['name']}.yaml"
    path.write_text(yaml.safe_dump(scn, sort_keys=False))
    if not adaptive:
        raise SystemExit("the baseline runs in projection mode only (the src_agent process is always adaptive)")
    out = subprocess.run([sys.executable, "-m", "rhino_cli.main", "run", str(path), "--json"], cwd=ROOT,
                         capture_output=True, text=True, timeout=900)
    res = json.loads(out.stdout)
    reqs = res.get("requests") or []
    items = res.get("items") or {}
    at_of = {i["id"]: i["at"] for i in scn["items"]}
    return {"requests": len(reqs), "delivered": sum(r["status"] == "delivered" for r in reqs),
            "pending": sum(r["status"] == "pending" for r in reqs),
            "wrong_place": sum(items.get(r["item"]) not in (r["to"], at_of[r["item"]], "robot") for r in reqs),
            "false_delivered": sum(r["status"] == "delivered" and items.get(r["item"]) != r["to"] for r in reqs),
            "same_colour_on_board": res.get("same_colour_letters_on_board", 0),
            "collisions": (res.get("robot") or {}).get("collisions"), "tour_time": res.get("sim_time")}


def summarise(name: str, runs: list[dict]) -> None:
    total = sum(r["requests"] for r in runs)
    delivered = sum(r["delivered"] for r in runs)
    print(f"{name:10s} success {delivered}/{total} = {delivered / max(total, 1):.1%}   mean tour {statistics.mean(r['tour_time'] for r in runs):7.1f} s"
          f"   wrong place {sum(r['wrong_place'] for r in runs)}   false 'delivered' {sum(r['false_delivered'] for r in runs)}"
          f"   pending at end {sum(r['pending'] for r in runs)}   same-colour letters on board {sum(r['same_colour_on_board'] for r in runs)}"
          + (f"   collisions {sum(r['collisions'] or 0 for r in runs)}" if "collisions" in runs[0] else ""))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--mode", choices=["projection", "system"], default="projection")
    args = ap.parse_args()
    km = MapKnowledge.from_map_file()
    scenarios = [random_scenario(km, args.seed + i) for i in range(args.n)]
    if args.mode == "projection":
        for adaptive, name in ((True, "SRC"), (False, "FCFS")):
            runs = [run_projected(s, km, adaptive) for s in scenarios]
            summarise(name, runs)
        return
    with tempfile.TemporaryDirectory() as tmp:
        runs = []
        for i, s in enumerate(scenarios):
            runs.append(run_system(s, True, Path(tmp)))
            print(f"  {s['name']}: {runs[-1]}", file=sys.stderr, flush=True)
        summarise("SRC", runs)


if __name__ == "__main__":
    main()
