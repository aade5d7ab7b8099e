"""How fast the PHAM projector samples, and how well it predicts the real system (book §4.5).

    .venv/bin/python bench/projection.py [--scenario FILE] [--n 200] [--profile [K]]
    .venv/bin/python bench/projection.py --validate REAL.jsonl [--bases DIR] [--n 200]

Speed: projects `--n` execution scenarios of a scenario's plan (`rhino project`'s code) and
prints scenarios per second (wall and per CPU second), timeline events per scenario and the
route planning the run needed (navigation functions computed, paths descended: the first
projections of a process plan their routes). `--profile K` projects them once more under
cProfile and prints the K functions with the most time of their own (and the K with the most
time below them): profiled runs take about four times as long, so the shares are what counts.

Validation: REAL.jsonl holds `rhino batch` results of scenarios written by
`src_agent.projection.validation.sampled_scenario` (a base scenario's robot, items and t=0
requests; doors drawn seed by seed from the projector's own exogenous model). Per base
scenario (looked up in --bases, default scenarios/) it projects N scenarios from the robot's
start belief and prints beside the real runs:

* order: the share of real runs whose delivery order is the projection's most probable one
  (and, since the real orders vary with the doors, the share of the real runs' own most
  frequent order: no predictor of one order can beat it), and the total variation distance
  between the projected and the real distribution of orders;
* times: the share of real delivery times inside the projected p10–p90 of that request;
* duration: the error of the projected mean tour duration (to idle or the horizon) against
  the real runs' mean sim time.
"""

from __future__ import annotations

import argparse
import cProfile
import io
import json
import pstats
import statistics
import sys
import time
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from src_agent.knowledge import MapKnowledge  # noqa: E402
from src_agent.projection.inference import (  # noqa: E402
    draw_samples,
    project_samples,
    project_scenario,
    start_snapshot,
    summarise,
)
from src_agent.projection.routes import routes_for  # noqa: E402
from world.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def speed(path: str, n: int, profile: int = 0) -> None:
    scenario = load_scenario(path)
    km = MapKnowledge.from_map_file(scenario.map)
    project_scenario(scenario, km, 20, 99)  # warm the route cache (navigation functions)
    routes = routes_for(km.name)
    plans, paths = routes.plans, routes.paths
    cpu = time.process_time()
    summary, _ = project_scenario(scenario, km, n, 0)
    cpu = time.process_time() - cpu
    events = summary["events_per_scenario"]
    print(f"{scenario.name}: {n} scenarios, {events} events each")
    print(
        f"  wall {summary['wall_time']:.2f} s: {summary['scenarios_per_s']:.1f} scenarios/s, "
        f"{summary['scenarios_per_s'] * events:.0f} events/s"
    )
    print(f"  CPU  {cpu:.2f} s: {n / cpu:.1f} scenarios per CPU second (target >= 100, goal 1000)")
    print(
        f"  route planning in the run: {routes.plans - plans} navigation functions computed, "
        f"{routes.paths - paths} paths descended (the rest were cached)"
    )
    if profile:
        print_profile(scenario, km, n, profile)


def print_profile(scenario: Any, km: MapKnowledge, n: int, k: int) -> None:
    """The same projections once more under cProfile: the `k` functions with the most time of
    their own, and the `k` with the most time spent below them."""
    profiler = cProfile.Profile()
    profiler.enable()
    project_scenario(scenario, km, n, 0)
    profiler.disable()
    for order, what in (("tottime", "own time"), ("cumtime", "time below them")):
        out = io.StringIO()
        stats = pstats.Stats(profiler, stream=out)
        stats.strip_dirs().sort_stats(order).print_stats(k)
        table = out.getvalue()
        print(f"\nprofile: the {k} functions with the most {what} ({n} scenarios, under cProfile)")
        print(table[table.index("   ncalls") :].rstrip())


def real_order(run: dict[str, Any], ids: list[str]) -> tuple[str, ...]:
    done = [q for q in run["requests"] if q["status"] == "delivered" and q["id"] in ids]
    return tuple(q["id"] for q in sorted(done, key=lambda q: q["delivered_at"]))


def validate_one(base: str, rs: list[dict[str, Any]], bases: Path, n: int) -> dict[str, Any]:
    scenario = load_scenario(bases / f"{base}.yaml")
    km = MapKnowledge.from_map_file(scenario.map)
    horizon = float(scenario.end.max_time)
    snap = start_snapshot(scenario, km)
    samples = draw_samples(snap, km, n, 0, horizon)
    t0 = time.perf_counter()
    records = project_samples(snap, km, samples, horizon)
    summary = summarise(scenario.name, snap, records, 0, time.perf_counter() - t0)
    ids = [q["id"] for q in summary["requests"]]
    projected = {tuple(o["order"]): o["probability"] for o in summary["outcomes"]}
    best = max(projected, key=lambda o: projected[o])
    real = Counter(real_order(r, ids) for r in rs)
    agree = real[best] / len(rs)
    ceiling = real.most_common(1)[0][1] / len(rs)
    tv = 0.5 * sum(abs(projected.get(o, 0.0) - real[o] / len(rs)) for o in set(projected) | set(real))
    inside = total = 0
    for q in summary["requests"]:
        d = q["delivered_at"]
        real_t = [
            x["delivered_at"]
            for r in rs
            for x in r["requests"]
            if x["id"] == q["id"] and x["status"] == "delivered"
        ]
        p_real = len(real_t) / len(rs)
        if d["p10"] is not None:
            inside += sum(d["p10"] <= t <= d["p90"] for t in real_t)
            total += len(real_t)
        print(
            f"  {q['id']} {q['item']} -> {q['to']}: P(delivered) projected {q['p_delivered']:.2f}, real "
            f"{p_real:.2f}; time projected p10/p50/p90 {d['p10']}/{d['p50']}/{d['p90']}, real p50 "
            f"{statistics.median(real_t) if real_t else None}"
        )
    proj_finish = statistics.fmean(r["finish"] for r in records)
    real_finish = statistics.fmean(float(r["sim_time"]) for r in rs)
    err = abs(proj_finish - real_finish) / real_finish
    frac = inside / total if total else float("nan")
    print(
        f"{base}: {len(rs)} real runs, {n} projected. Order: projected mode {list(best)} "
        f"(P {projected[best]:.2f}) is the real order in {agree:.0%} (target >= 90 %; the real runs' own "
        f"most frequent order: {ceiling:.0%}), TV distance {tv:.2f}. Real delivery times in the projected "
        f"p10-p90: {frac:.0%} (>= 80 %). Mean duration projected {proj_finish:.0f} s, "
        f"real {real_finish:.0f} s: error {err:.1%} (<= 10 %)"
    )
    print(f"  real orders {dict(real.most_common(5))}; projected {dict(list(projected.items())[:5])}")
    return {"base": base, "agree": agree, "ceiling": ceiling, "tv": tv, "inside": frac, "duration_error": err}


def validate(real: str, bases: Path, n: int) -> int:
    runs = [json.loads(line) for line in Path(real).read_text().splitlines() if line.strip()]
    groups: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for r in runs:
        if r.get("ok") and r.get("requests") is not None:
            groups[r["scenario"].rsplit("-doors-", 1)[0]].append(r)
    rows = [validate_one(base, rs, bases, n) for base, rs in sorted(groups.items())]
    print("\n| scenario | real runs | order = projected mode | real mode share | TV distance", end="")
    print(" | times in p10-p90 | duration error |")
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| {row['base']} | {len(groups[row['base']])} | {row['agree']:.0%} | {row['ceiling']:.0%} | "
            f"{row['tv']:.2f} | {row['inside']:.0%} | {row['duration_error']:.1%} |"
        )
    return 0


def main() -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--scenario", default=str(ROOT / "scenarios" / "fig-1-3-b.yaml"))
    ap.add_argument("--n", type=int, default=200)
    ap.add_argument("--validate", metavar="REAL_JSONL")
    ap.add_argument("--bases", type=Path, default=ROOT / "scenarios", help="where the base scenarios are")
    ap.add_argument(
        "--profile", type=int, nargs="?", const=15, default=0, metavar="K", help="print a profile (top K)"
    )
    args = ap.parse_args()
    if args.validate:
        return validate(args.validate, args.bases, args.n)
    speed(args.scenario, args.n, args.profile)
    return 0


if __name__ == "__main__":
    sys.exit(main())
