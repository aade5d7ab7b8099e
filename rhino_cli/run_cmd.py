"""`rhino run SCENARIO`: its parser and handler; the work is `rhino_cli.run`'s (imported when it runs)."""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("run", help="run a scenario headless to its end and print the result")
    s.add_argument("scenario")
    s.add_argument("--speed", type=positive, help="sim seconds per wall second (default: the scenario's)")
    s.add_argument("--seed", type=int)
    s.add_argument("--json", action="store_true", help="print only the result JSON on stdout")
    s.add_argument("--inproc", action="store_true", help="host all modules in one process")
    s.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from rhino_cli.run import run as run_scenario

    return run_scenario(args.scenario, args.speed, args.json, args.seed, args.inproc)
