"""`rhino world door ROOM open|close`: an exogenous event, one call of the world's door service."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("world", help="exogenous events in the world")
    wsub = s.add_subparsers(dest="world_command", required=True, metavar="EVENT")
    d = wsub.add_parser("door", help="a person moves a door")
    d.add_argument("room")
    d.add_argument("state", choices=["open", "close"])
    d.set_defaults(handler=door)


def door(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools
    from tcx import keys

    door = json.dumps({"room": args.room, "state": args.state})
    return bus_tools.call(keys.srv("world", "door"), door, 3.0)
