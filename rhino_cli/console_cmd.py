"""`rhino console`: its parser and handler; the TUI is `rhino_cli.console`'s (rich, imported when it runs)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("console", help="operator console (TUI): map, modules, fluents, plan, events; q quits")
    s.add_argument("--duration", type=float, help="close after this many seconds")
    s.set_defaults(handler=console)


def console(args: argparse.Namespace) -> int:
    from rhino_cli.console import console as run_console

    return run_console(args.duration)
