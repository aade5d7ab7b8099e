"""`rhino tours stats`: what the tour guide has learned about travel times (book §6.2.2).

Reads the travel-time table (`src_agent.tours.travel_times`; default `travel-times.sqlite` in
RHINO_DATA_DIR) without a bus: one row per directed exhibit pair with its number of examples
and maximum-likelihood mean and standard deviation, and the total number of examples (the
book's model used 1,016). A table that is not there yet is no error: nothing has been learned.
"""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    t = sub.add_parser("tours", help="museum tours (MINERVA, book §6.2): the learned travel times")
    what = t.add_subparsers(dest="tours_command", metavar="VERB", required=True)
    s = what.add_parser("stats", help="the travel-time table: examples and estimates per exhibit pair")
    s.add_argument("--db", metavar="FILE", help="the table (default: data/travel-times.sqlite)")
    s.add_argument("--json", action="store_true", help='print {"db", "examples", "pairs": [...]} instead')
    s.set_defaults(handler=stats)


def stats(args: argparse.Namespace) -> int:
    import logging
    import sqlite3
    import warnings
    from pathlib import Path

    from src_agent.tours.travel_times import TravelTimes, default_path

    path = Path(args.db) if args.db else default_path()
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
    logging.getLogger("src_agent.tours").addHandler(
        logging.NullHandler()
    )  # the warning is printed once, below
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            times = TravelTimes(path)
        for w in caught:
            print(f"rhino tours stats: warning: {w.message}", file=sys.stderr)
        with times:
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
