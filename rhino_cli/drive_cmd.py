"""`rhino drive [PLACE...]`: its parser and handler; the driving is `rhino_cli.drive`'s (imported on use)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "drive", help="drive the robot along a route of map places (demo of the functional layer)"
    )
    s.add_argument("places", nargs="*", default=["A-117", "hallway-east", "parking"])
    s.set_defaults(handler=drive)


def drive(args: argparse.Namespace) -> int:
    from rhino_cli.drive import drive as drive_along

    return drive_along(args.places)
