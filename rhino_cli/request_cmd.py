"""`rhino request ITEM TO --at PLACE [--before HH:MM]`: a delivery request, one call of the SRC's
service; `--find ROOM[:RELATION:LANDMARK]:P` (repeated) instead of `--at` makes it a search for
the item from the hints (book §6.4.3: "probably in A-120, next to Michael's desk, or in A-111")."""

from __future__ import annotations

import argparse
import json
from typing import Any

RELATIONS = ("in", "next-to", "in-front-of", "on")


def hint(text: str) -> dict[str, Any]:
    """`A-111:0.3` (somewhere in the room) or `A-120:next-to:michael-desk:0.6` → a hint."""
    parts = text.split(":")
    if len(parts) not in (2, 4):
        raise argparse.ArgumentTypeError(f"not a hint: {text!r} (ROOM:P or ROOM:RELATION:LANDMARK:P)")
    try:
        p = float(parts[-1])
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a probability: {parts[-1]!r} in {text!r}") from None
    if not 0.0 < p <= 1.0:
        raise argparse.ArgumentTypeError(f"a hint's probability must be in (0, 1], got {p:g}")
    room, relation, landmark = (parts[0], "in", None) if len(parts) == 2 else parts[:3]
    if relation not in RELATIONS:
        raise argparse.ArgumentTypeError(f"unknown relation {relation!r} (one of {', '.join(RELATIONS)})")
    return {"room": room, "relation": relation, "landmark": landmark, "p": p}


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("request", help="give the running SRC a delivery request (or a search with --find)")
    s.add_argument("item", help="the item's designator, <colour>-<kind> (red-letter)")
    s.add_argument("to", help="destination (furniture, place, room or person)")
    where = s.add_mutually_exclusive_group(required=True)
    where.add_argument("--at", help="where the item lies now (furniture)")
    where.add_argument(
        "--find",
        type=hint,
        action="append",
        metavar="ROOM[:RELATION:LANDMARK]:P",
        help="search for the item (a letter): where it probably is; repeat for several hints",
    )
    s.add_argument("--before", help="deadline, time of day HH:MM")
    s.set_defaults(handler=request)


def request(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools
    from tcx import keys

    req = {
        "item": args.item,
        "to": args.to,
        **({"at": args.at} if args.at else {"hints": args.find}),
        **({"before": args.before} if args.before else {}),
    }
    return bus_tools.call(keys.srv("src_agent", "request"), json.dumps(req), 5.0)
