"""`rhino request ITEM TO --at PLACE [--before HH:MM]`: a delivery request, one call of the SRC's service."""

from __future__ import annotations

import argparse
import json


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("request", help="give the running SRC a delivery request")
    s.add_argument("item")
    s.add_argument("to", help="destination (furniture, place, room or person)")
    s.add_argument("--at", required=True, help="where the item lies now (furniture)")
    s.add_argument("--before", help="deadline, time of day HH:MM")
    s.set_defaults(handler=request)


def request(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools

    req = {
        "item": args.item,
        "to": args.to,
        "at": args.at,
        **({"before": args.before} if args.before else {}),
    }
    from tcx import keys

    return bus_tools.call(keys.srv("src_agent", "request"), json.dumps(req), 5.0)
