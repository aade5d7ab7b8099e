"""`rhino trace | fluents | plan | tasks [--json]`: one parser each, one handler (`rhino_cli.src_views`)."""

from __future__ import annotations

import argparse

VIEWS = (
    ("trace", "the SRC's event trace"),
    ("fluents", "the SRC's fluents"),
    ("plan", "the running plan as RPL text"),
    ("tasks", "the SRC's task tree with statuses"),
)


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    for name, text in VIEWS:
        s = sub.add_parser(name, help=text)
        s.add_argument("--json", action="store_true")
        s.set_defaults(handler=show)


def show(args: argparse.Namespace) -> int:
    from rhino_cli import src_views

    return src_views.show(args.command, args.json)
