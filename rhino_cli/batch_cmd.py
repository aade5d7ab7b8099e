"""`rhino batch`: its parser and handler; the work is `rhino_cli.batch`'s (imported when it runs)."""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import count, positive, seconds, seeds


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "batch",
        help="run many isolated scenario runs in parallel on dask.distributed; `batch summarise FILE`",
        description="Run every SCENARIO with every seed (and variant), each a whole `rhino run` on a "
        "system of its own (router port, SMTP port, run directory), on a dask LocalCluster of --workers "
        "processes or on an existing cluster (--scheduler tcp://host:8786). Results are appended to "
        "--out as JSON lines as runs end; a crashed or timed-out run is a result with its error. "
        "`rhino batch summarise FILE [--by scenario|variant|both] [--plot out.png]` prints the figures.",
    )
    s.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files (or: summarise FILE)")
    s.add_argument("--seeds", type=seeds, default=[0], help="seeds, e.g. 0-19 or 0,3,5-7 (default 0)")
    s.add_argument(
        "--workers",
        type=count,
        help="local worker processes (default: one per two cores; a whole system keeps ~1.6 cores busy)",
    )
    s.add_argument("--scheduler", help="address of an existing dask scheduler, e.g. tcp://host:8786")
    s.add_argument("--out", help="results file (JSON lines; default batch-<date-time>.jsonl here)")
    s.add_argument("--resume", action="store_true", help="skip the runs already in --out")
    s.add_argument("--speed", type=positive, help="sim speed of every run (default: each scenario's)")
    s.add_argument(
        "--variant",
        action="append",
        metavar="NAME[:KEY=VALUE,...]",
        help="a controller variant, e.g. fcfs:RHINO_SRC_ADAPTIVE=false (repeatable; default: one, 'default')",
    )
    s.add_argument("--timeout", type=seconds, help="wall seconds before a run is stopped (default 1000)")
    s.add_argument("--project", action="store_true", help="project the runs (plans on causal models)")
    s.add_argument("--chaos", type=positive, metavar="RATE", help="`rhino chaos --rate RATE` beside each run")
    s.add_argument("--by", default="both", choices=["scenario", "variant", "both"], help="summarise: groups")
    s.add_argument("--plot", help="summarise: write a PNG of durations and success rates")
    s.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from rhino_cli.batch import batch, summarise

    if args.scenarios[0] == "summarise":
        return summarise(args.scenarios[1:], args.by, args.plot)
    return batch(args)
