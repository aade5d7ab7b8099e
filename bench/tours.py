"""Book Fig. 6.10 (§6.2.2, MINERVA): tours composed on the fly from learned travel times against
static tours, on the whole system in the museum.

    .venv/bin/python bench/tours.py [--tours 30] [--budget 360] [--training-trips 1000]
                                    [--data DIR] [--fresh] [--workers N] [--json] [--plot PNG]

Everything runs as `rhino batch` campaigns (dask; each run a whole system of its own: router,
world with visitors, twenty modules, the guide SRC) that share one travel-time table,
`DIR/travel-times.sqlite` (`RHINO_DATA_DIR` of every run).

1. *Training day*: runs at different hours of the museum's day (its visitor schedule: 4 people
   at ten, 12 at noon, 8 at three) in which the guide drives rehearsal tours — random walks over
   the 77 tour pairs, each exhibit named but not talked about — until the table holds
   `--training-trips` examples (the legs from and back to the central area count: tours start
   and end there). The guide records every uninterrupted trip (`Guide._record_trip`); nothing
   here writes the table.
2. *Evaluation*: `--tours` static tours (`compose.static_tours`: fixed sequences of tour pairs,
   each the best fit to the budget under the distance prior among random walks — precomposed,
   never revised) and as many on-the-fly tours (`tour: {budget_s}`: composed at the start and
   after every presentation from the learned table, TOUR-COMPOSITION), `--per-run` tours per
   run, run k of either kind with the same seed and hour (the same crowd).

The durations are those the guide reports (`rhino run --json` "tours": start to return to the
central area); only tours that ended `completed` count, the others are listed. Beside them, what
projection predicted from the table as the evaluation began (`src_agent.projection.tours`: the
guide's plans on sampled trips), to be checked against these real tours. The table puts the
book's figures beside ours; `--plot` draws both histograms (matplotlib); `--json` prints exactly
`{"budget", "static": {"n", "mean", "std", "min", "max"}, "learned": {...}}`.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import random
import statistics
import sys
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from maps.satd import SatdMap  # noqa: E402
from rhino_cli.campaign.executor import execute  # noqa: E402
from rhino_cli.campaign.runs import RunSpec  # noqa: E402
from src_agent.projection.tours import project_tours  # noqa: E402
from src_agent.tours.compose import Tour, static_tours  # noqa: E402
from src_agent.tours.travel_times import PriorTimes, TravelTimes, positions_of  # noqa: E402

# Fig. 6.10: tour durations in seconds, static (before learning) and learned
BOOK = {
    "static": {"mean": 398.0, "std": 204.0, "min": 121.0, "max": 925.0},
    "learned": {"mean": 384.0, "std": 38.0, "min": 321.0, "max": 462.0},
}
VISITORS = {"attracted": 0.1, "schedule": [["10:00", 4], ["12:00", 12], ["15:00", 8]]}
HOURS = ("10:00", "11:30", "12:00", "13:30", "14:30", "15:30")  # when the runs are, in turn
START_POSE = [20.0, 8.5, 0.0]  # the central area: tours start and end there
WALK = 12  # exhibits per rehearsal tour (13 trips with the legs from and back to the centre)
TRIPS_PER_RUN = 260
# a whole system (twenty processes) runs the museum at ~10x on two cores; two of them on two cores
# reached only 2.3x and 1.3x each (training runs 102/103): one run per two cores is the most trips
WORKERS = max(1, (os.cpu_count() or 2) // 2)


def say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def scenario(
    name: str, seed: int, clock: str, tours: list[dict[str, Any]], max_time: float, speed: float = 20
) -> dict:
    """A museum scenario asking for `tours` one after another (they queue at the guide)."""
    return {
        "name": name,
        "map": "museum",
        "speed": speed,
        "clock": clock,
        "seed": seed,
        "robot": {"pose": START_POSE},
        "visitors": VISITORS,
        "events": [{"at": 5 + i, "tour": t} for i, t in enumerate(tours)],
        "end": {"max_time": max_time, "when": "idle"},
    }


def random_walk(rng: random.Random, neighbours: dict[str, list[str]], length: int) -> list[str]:
    """A walk over the tour pairs visiting each exhibit at most once (shorter if it gets stuck)."""
    walk = [rng.choice(sorted(neighbours))]
    while len(walk) < length:
        options = [x for x in neighbours[walk[-1]] if x not in walk]
        if not options:
            break
        walk.append(rng.choice(options))
    return walk


def spec(scn: dict, variant: str, data: Path, timeout: float) -> RunSpec:
    return RunSpec(
        scenario=scn["name"],
        text=yaml.safe_dump(scn, sort_keys=False),
        seed=scn["seed"],
        variant=variant,
        env={"RHINO_DATA_DIR": str(data)},
        timeout=timeout,
    )


def campaign(specs: list[RunSpec], out: Path, workers: int) -> list[dict[str, Any]]:
    def show(res: dict[str, Any]) -> None:
        tours = res.get("tours") or []
        ended = [t.get("ended") for t in tours]
        wall = res.get("wall_time")
        state = "ok" if res.get("ok") else f"FAILED: {res.get('error')}"
        say(f"  {res['id']}: {state}; {len(tours)} tours {ended.count('completed')} completed; wall {wall} s")

    return execute(specs, out, workers=workers, on_result=show)


def train(satd: SatdMap, data: Path, trips: int, workers: int, out: Path) -> int:
    """Rehearsal runs until the table holds `trips` examples; the examples it holds then."""
    neighbours: dict[str, list[str]] = {name: [] for name in satd.exhibits}
    for a, b in sorted(tuple(sorted(p)) for p in satd.tour_pairs):
        neighbours[a].append(b)
        neighbours[b].append(a)
    with TravelTimes.for_map(satd, data / "travel-times.sqlite") as table:
        have = table.examples()
    done = past_training_runs(out)  # a resumed day goes on with new seeds, hours and walks
    round_no = 0
    while have < trips:
        runs = max(1, min(workers, math.ceil((trips - have) / TRIPS_PER_RUN)))
        say(
            f"training day: {have} of {trips} trips in the table; {runs} rehearsal run(s) of ~{TRIPS_PER_RUN}"
        )
        specs = []
        for i in range(runs):
            k = done + round_no * workers + i
            rng = random.Random(1000 + k)
            walks = [random_walk(rng, neighbours, WALK) for _ in range(math.ceil(TRIPS_PER_RUN / (WALK + 1)))]
            tours = [{"exhibits": w, "rehearsal": True} for w in walks]
            # speed 10, not 20: `rhino run` gives up after max_time / (0.2 * speed) wall s, and two
            # rehearsal systems on two cores reach only ~2x (all driving, no talks)
            max_time = 25 * TRIPS_PER_RUN
            scn = scenario(f"training-{k}", 100 + k, HOURS[k % len(HOURS)], tours, max_time, speed=10)
            specs.append(spec(scn, "training", data, 3600.0))
        campaign(specs, out, workers)
        with TravelTimes.for_map(satd, data / "travel-times.sqlite") as table:
            now = table.examples()
        if now == have:
            raise SystemExit("training: no trip was learned in a whole round (see the runs' errors above)")
        have, round_no = now, round_no + 1
    return have


def logged(out: Path) -> list[dict[str, Any]]:
    """The results the campaign log `out` holds, in the order the runs ended."""
    if not out.exists():
        return []
    return [json.loads(line) for line in out.read_text().splitlines() if line.strip()]


def past_training_runs(out: Path) -> int:
    """How many training runs the campaign log `out` already holds."""
    return sum(1 for res in logged(out) if res.get("variant") == "training")


def static_set(satd: SatdMap, n: int, budget: float) -> list[Tour]:
    """The `n` static tours (fixed by their seed): each fits the budget under the prior."""
    prior = PriorTimes(positions_of(satd))
    fixed = static_tours(satd.exhibits, satd.tour_pairs, n, seed=6, times=prior, budget_s=budget)
    if len(fixed) < n:
        raise SystemExit(f"only {len(fixed)} different static tours fit the budget, {n} asked for")
    return fixed


def projected(satd: SatdMap, data: Path, fixed: list[Tour], budget: float) -> dict[str, dict[str, Any]]:
    """What projection predicts from the table as the evaluation starts (`src_agent.projection.tours`):
    200 executions of the on-the-fly tour, 10 of each static tour (its durations pooled)."""
    with TravelTimes.for_map(satd, data / "travel-times.sqlite") as table:
        learned = project_tours(satd, table, budget_s=budget, n=200, seed=1)
        static = [project_tours(satd, table, exhibits=t.exhibits, n=10, seed=2).durations for t in fixed]
    return {"static": stats([d for ds in static for d in ds]), "learned": stats(learned.durations)}


def evaluate(
    data: Path, fixed: list[Tour], per_run: int, budget: float, workers: int, out: Path
) -> dict[str, list[dict[str, Any]]]:
    """The static tours `fixed` and as many learned ones; the tours each kind's runs reported."""
    n = len(fixed)
    specs = []
    for r in range(math.ceil(n / per_run)):
        chunk = fixed[r * per_run : (r + 1) * per_run]
        clock, seed = HOURS[r % len(HOURS)], 300 + r
        static = [{"exhibits": list(t.exhibits), "budget_s": budget} for t in chunk]
        learned = [{"budget_s": budget} for _ in chunk]
        horizon = 3 * budget * len(chunk) + 300
        specs.append(spec(scenario(f"static-{r}", seed, clock, static, horizon), "static", data, 3600.0))
        specs.append(spec(scenario(f"learned-{r}", seed, clock, learned, horizon), "learned", data, 3600.0))
    kept = evaluation_so_far(out)
    to_run = [sp for sp in specs if sp.id not in kept]
    say(
        f"evaluation: {n} static and {n} learned tours of {budget:g} s in {len(specs)} runs"
        + (f" ({len(specs) - len(to_run)} of them already run, kept)" if len(to_run) < len(specs) else "")
    )
    results = [kept[sp.id] for sp in specs if sp.id in kept] + campaign(to_run, out, workers)
    return {
        kind: [t for r in results if r.get("variant") == kind for t in (r.get("tours") or [])]
        for kind in ("static", "learned")
    }


def evaluation_so_far(out: Path) -> dict[str, dict[str, Any]]:
    """The evaluation runs the campaign log `out` holds since its last training run, by id (a
    stopped evaluation goes on where it stopped; one begun before more training is not kept)."""
    kept: dict[str, dict[str, Any]] = {}
    for res in logged(out):
        if res.get("variant") == "training":
            kept.clear()
        elif res.get("variant") in ("static", "learned") and res.get("ok"):
            kept[res["id"]] = res
    return kept


def stats(durations: list[float]) -> dict[str, Any]:
    if not durations:
        return {"n": 0, "mean": None, "std": None, "min": None, "max": None}
    return {
        "n": len(durations),
        "mean": round(statistics.fmean(durations), 1),
        "std": round(statistics.stdev(durations), 1) if len(durations) > 1 else 0.0,
        "min": round(min(durations), 1),
        "max": round(max(durations), 1),
    }


def completed(tours: list[dict[str, Any]]) -> list[float]:
    return [float(t["duration"]) for t in tours if t.get("ended") == "completed" and t.get("duration")]


def print_table(
    budget: float,
    figures: dict[str, dict[str, Any]],
    tours: dict[str, list[dict]],
    predicted: dict[str, dict[str, Any]],
) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"Tour durations (s), budget {budget:g} s — book Fig. 6.10 beside this system")
    columns = (
        "tours",
        "n",
        "mean ± std",
        "min",
        "max",
        "projected",
        "book: mean ± std",
        "book: min",
        "book: max",
    )
    for col in columns:
        table.add_column(col, justify="right" if col != "tours" else "left")
    for kind in ("static", "learned"):
        f, b = figures[kind], BOOK[kind]
        mean = "-" if f["mean"] is None else f"{f['mean']:.0f} ± {f['std']:.0f}"
        table.add_row(
            kind,
            str(f["n"]),
            mean,
            "-" if f["min"] is None else f"{f['min']:.0f}",
            "-" if f["max"] is None else f"{f['max']:.0f}",
            f"{predicted[kind]['mean']:.0f} ± {predicted[kind]['std']:.0f}" if predicted[kind]["n"] else "-",
            f"{b['mean']:.0f} ± {b['std']:.0f}",
            f"{b['min']:.0f}",
            f"{b['max']:.0f}",
        )
    console = Console(stderr=True)
    console.print(table)
    s, learned = figures["static"], figures["learned"]
    if s["std"] and learned["std"] is not None and learned["mean"] is not None:
        ratio = s["std"] / learned["std"] if learned["std"] else math.inf
        off = 100.0 * (learned["mean"] - budget) / budget
        console.print(
            f"learned mean {off:+.1f} % of the budget (target within 10 %); "
            f"spread static/learned {ratio:.1f}x (target >= 5x; the book's 5.4x)"
        )
    for kind in ("static", "learned"):
        other = [f"{t['id']} {t.get('ended')}" for t in tours[kind] if t.get("ended") != "completed"]
        if other:
            console.print(f"{kind}: not completed (not counted): {', '.join(other)}")


def plot(budget: float, tours: dict[str, list[dict]], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(9, 3.2), sharey=True)
    durations = {kind: completed(ts) for kind, ts in tours.items()}
    top = max([budget * 1.6, *(max(d) for d in durations.values() if d)])
    bins = [i * 30.0 for i in range(int(top // 30) + 2)]
    for ax, kind in zip(axes, ("static", "learned"), strict=True):
        ax.hist(durations[kind], bins=bins, color="tab:blue" if kind == "learned" else "tab:grey")
        ax.axvline(budget, color="tab:red", linestyle="--", label=f"budget {budget:g} s")
        ax.set_title(f"{kind} tours (n={len(durations[kind])})")
        ax.set_xlabel("duration (s)")
        ax.legend()
    axes[0].set_ylabel("tours")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    say(f"histogram: {path}")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tours", type=int, default=30, help="tours of each kind (default 30)")
    ap.add_argument("--per-run", type=int, default=5, help="tours per evaluation run (default 5)")
    ap.add_argument("--budget", type=float, default=360.0, help="time budget of a tour, s (default 360)")
    ap.add_argument("--training-trips", type=int, default=1000, help="examples the table must hold first")
    ap.add_argument("--data", type=Path, default=ROOT / "data" / "bench-tours", help="the shared data dir")
    ap.add_argument("--fresh", action="store_true", help="start from an empty travel-time table")
    ap.add_argument(
        "--workers", type=int, default=WORKERS, help=f"runs at once (default {WORKERS}: one per two cores)"
    )
    ap.add_argument("--plot", type=Path, default=ROOT / "docs" / "img" / "tours-fig-6-10.png")
    ap.add_argument("--json", action="store_true", help="print only the figures as JSON on stdout")
    args = ap.parse_args()
    if args.tours < 2 or args.per_run < 1 or args.budget <= 0 or args.training_trips < 0:
        ap.error("--tours >= 2, --per-run >= 1, --budget > 0 and --training-trips >= 0 please")
    satd = SatdMap.load("museum")
    data = args.data.resolve()
    data.mkdir(parents=True, exist_ok=True)
    if args.fresh:
        for f in data.glob("travel-times.sqlite*"):
            f.unlink()
    out = data / "runs.jsonl"
    learned_from = train(satd, data, args.training_trips, args.workers, out)
    fixed = static_set(satd, args.tours, args.budget)
    predicted = projected(satd, data, fixed, args.budget)  # before the evaluation adds its trips
    tours = evaluate(data, fixed, args.per_run, args.budget, args.workers, out)
    figures = {kind: stats(completed(ts)) for kind, ts in tours.items()}
    say(f"the learned tours were composed from a table of >= {learned_from} trips")
    print_table(args.budget, figures, tours, predicted)
    plot(args.budget, tours, args.plot)
    result = {"budget": args.budget, "static": figures["static"], "learned": figures["learned"]}
    record = {**result, "projected": predicted, "training_trips": learned_from, "tours": tours}
    (data / "figures.json").write_text(json.dumps(record, indent=1) + "\n")
    if args.json:
        print(json.dumps(result))
    return 0


if __name__ == "__main__":
    sys.exit(main())
