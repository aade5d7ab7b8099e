"""`rhino console`: its parser and handler; the TUI is `rhino_cli.console`'s (Textual, imported when run)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "console", help="operator console (TUI): map, modules, fluents, plan, events, actions; q quits"
    )
    s.add_argument("--duration", type=float, help="close after this many seconds")
    s.add_argument("--replay", metavar="FILE", help="show a recording (MCAP) with a time slider instead")
    s.set_defaults(handler=console)


def console(args: argparse.Namespace) -> int:
    from rhino_cli.console.app import run

    return run(args.duration, args.replay)
