"""`rhino learn nav`: its parser and handler; the session is `rhino_cli.learn`'s (imported on use)."""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import positive


def _count(lo: int, hi: int):  # type: ignore[no-untyped-def]
    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
        if not lo <= n <= hi:
            raise argparse.ArgumentTypeError(f"must be from {lo} to {hi}")
        return n

    return parse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("learn", help="XFRMLEARN: learn navigation plans from the robot's own runs")
    what = s.add_subparsers(dest="learn_command", metavar="WHAT", required=True)
    n = what.add_parser(
        "nav",
        help="a learning session on one navigation task (its own system: detect, diagnose, revise, test)",
    )
    n.add_argument("--from", dest="start", required=True, metavar="PLACE", help="where the task starts")
    n.add_argument("--to", dest="goal", required=True, metavar="PLACE", help="where it ends")
    n.add_argument("--revisions", type=_count(1, 20), default=4, help="learning cycles at most (default 4)")
    n.add_argument("--runs", type=_count(2, 50), default=7, help="runs of each plan per test (default 7)")
    n.add_argument("--speed", type=positive, default=20.0, help="sim seconds per wall second (default 20)")
    n.add_argument("--seed", type=int, default=0, help="seed of the world and of the rule choice")
    n.add_argument("--plans", metavar="FILE", help="plan library (default: data/nav-plans.json)")
    n.add_argument("--plot", metavar="FILE", help="draw skeleton, flaws, traces and the learned plan (PNG)")
    n.add_argument("--json", action="store_true", help="print only the session's result JSON on stdout")
    n.set_defaults(handler=learn_nav)
    show = what.add_parser("show", help="print the plan library's learned navigation plans (RPL)")
    show.add_argument("--plans", metavar="FILE", help="plan library (default: data/nav-plans.json)")
    show.set_defaults(handler=learn_show)


def learn_nav(args: argparse.Namespace) -> int:
    from rhino_cli.learn import learn_nav as session

    return session(
        args.start,
        args.goal,
        args.revisions,
        args.runs,
        args.speed,
        args.seed,
        args.plans,
        args.plot,
        args.json,
    )


def learn_show(args: argparse.Namespace) -> int:
    from rhino_cli.learn import show

    return show(args.plans)
