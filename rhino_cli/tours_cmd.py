"""`rhino tours stats` and `rhino tours project`: what the tour guide has learned about travel
times (book §6.2.2), and what it predicts from them.

`stats` reads the travel-time table (`src_agent.tours.travel_times`; default
`travel-times.sqlite` in RHINO_DATA_DIR) without a bus: one row per directed exhibit pair with
its number of examples and maximum-likelihood mean and standard deviation, and the total number
of examples (the book's model used 1,016). A table that is not there yet is no error: nothing
has been learned. `project` samples a tour's execution from the table
(`src_agent.projection.tours`): its duration against its budget, the exhibits it gets to; no
system runs and the table is not written.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from rhino_cli.argtypes import samples, seconds, seed


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    t = sub.add_parser("tours", help="museum tours (MINERVA, book §6.2): the learned travel times")
    what = t.add_subparsers(dest="tours_command", metavar="VERB", required=True)
    s = what.add_parser("stats", help="the travel-time table: examples and estimates per exhibit pair")
    s.add_argument("--db", metavar="FILE", help="the table (default: data/travel-times.sqlite)")
    s.add_argument("--json", action="store_true", help='print {"db", "examples", "pairs": [...]} instead')
    s.set_defaults(handler=stats)
    p = what.add_parser(
        "project",
        help="predict a tour's duration from the learned table (sampled, the guide's own plans)",
        description="Run the tour guide's plans and its TOUR-COMPOSITION adaptor on a virtual clock, "
        "trip times drawn from the travel-time table (the prior where it has no example), and print the "
        "tour's predicted duration, its spread and how often it overruns its budget.",
    )
    p.add_argument("--budget", type=seconds, default=360.0, help="time budget, s (default 360)")
    p.add_argument("--topic", help="a tour about this topic only")
    p.add_argument("--exhibits", help="a static tour of these exhibits, comma-separated, in order")
    p.add_argument("--n", type=samples, default=200, help="execution scenarios to sample (default 200)")
    p.add_argument("--seed", type=seed, default=0)
    p.add_argument("--db", metavar="FILE", help="the table (default: data/travel-times.sqlite)")
    p.add_argument("--json", action="store_true", help="print only the summary JSON")
    p.set_defaults(handler=project)


def _table_path(args: argparse.Namespace) -> Path:
    from src_agent.tours.travel_times import default_path

    return Path(args.db) if args.db else default_path()


def _open(path: Path, verb: str, positions: Any = None) -> Any:
    """The table at `path` (a corrupt one is rebuilt, with its warning printed once)."""
    import logging
    import warnings

    from src_agent.tours.travel_times import TravelTimes

    logging.getLogger("src_agent.tours").addHandler(logging.NullHandler())  # printed once, below
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        times = TravelTimes(path, positions)
    for w in caught:
        print(f"rhino tours {verb}: warning: {w.message}", file=sys.stderr)
    return times


def stats(args: argparse.Namespace) -> int:
    import sqlite3

    path = _table_path(args)
    if not path.is_file():
        if path.exists():
            print(f"rhino tours stats: {path} is not a file", file=sys.stderr)
            return 2
        if args.json:
            print(json.dumps({"db": str(path), "examples": 0, "pairs": []}))
        else:
            print(f"no travel-time table at {path} yet: 0 examples (one is recorded each time the robot")
            print("has moved from one exhibit to another)")
        return 0
    try:
        with _open(path, "stats") as times:
            examples, pairs = times.examples(), times.pairs()
    except sqlite3.Error as exc:
        print(f"rhino tours stats: cannot read {path}: {exc}", file=sys.stderr)
        return 1
    if args.json:
        rows = [{"from": p.src, "to": p.dst, "n": p.n, "mean": p.mean, "std": p.std} for p in pairs]
        print(json.dumps({"db": str(path), "examples": examples, "pairs": rows}, indent=2))
        return 0
    from rich.console import Console
    from rich.table import Table

    table = Table(title="learned travel times between exhibits (s), maximum likelihood")
    table.add_column("from")
    table.add_column("to")
    for column in ("n", "mean", "std"):
        table.add_column(column, justify="right")
    for p in pairs:
        table.add_row(p.src, p.dst, str(p.n), f"{p.mean:.1f}", f"{p.std:.1f}")
    console = Console(file=sys.stdout)
    if pairs:
        console.print(table)
    console.print(f"{examples} examples over {len(pairs)} directed pairs in {path}")
    return 0


def project(args: argparse.Namespace) -> int:
    import sqlite3

    from maps.satd import SatdMap
    from src_agent.projection.tours import project_tours
    from src_agent.tours.travel_times import PriorTimes, positions_of

    satd = SatdMap.load("museum")
    path = _table_path(args)
    if path.exists() and not path.is_file():
        print(f"rhino tours project: {path} is not a file", file=sys.stderr)
        return 2
    exhibits = [e.strip() for e in args.exhibits.split(",") if e.strip()] if args.exhibits else None
    table = None
    try:
        table = _open(path, "project", positions_of(satd)) if path.is_file() else None
        learned = table.examples() if table is not None else 0
        result = project_tours(
            satd,
            table if table is not None else PriorTimes(positions_of(satd)),
            budget_s=args.budget,
            topic=args.topic,
            exhibits=exhibits,
            n=args.n,
            seed=args.seed,
        )
    except ValueError as exc:  # an unknown topic or exhibit, a budget out of range
        print(f"rhino tours project: {exc}", file=sys.stderr)
        return 2
    except sqlite3.Error as exc:
        print(f"rhino tours project: cannot read {path}: {exc}", file=sys.stderr)
        return 1
    finally:
        if table is not None:
            table.close()
    summary = {**result.summary(), "examples": learned, "db": str(path)}
    if args.json:
        print(json.dumps(summary))
        return 0
    kind = f"static tour {', '.join(exhibits)}" if exhibits else f"tour about {args.topic or 'anything'}"
    source = f"{learned} learned trips in {path}" if learned else "the distance prior (no table yet)"
    print(f"{kind}, budget {args.budget:g} s, from {source}; {summary['n']} sampled executions:")
    if summary["n"]:
        print(
            f"  duration {summary['mean']:.1f} ± {summary['std']:.1f} s (min {summary['min']:.1f}, "
            f"max {summary['max']:.1f}); over budget in {100 * summary['p_over_budget']:.0f} %; "
            f"{summary['exhibits_mean']:.1f} exhibits on average"
        )
    return 0
