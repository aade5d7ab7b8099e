"""`rhino replay FILE`: its parser and handler; the work is `rhino_cli.replay`'s (imported when it runs)."""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("replay", help="publish an MCAP recording onto a bus of its own, at its sim times")
    s.add_argument("file", help="the recording (its first part: run.mcap; run.1.mcap, ... follow)")
    s.add_argument("--speed", type=positive, help="sim seconds per wall second (default: as recorded)")
    s.add_argument(
        "--keys", metavar="GLOB", help="key expression of what to replay (default: everything recorded)"
    )
    s.add_argument("--from", dest="start", type=float, metavar="T", help="first sim second replayed")
    s.add_argument("--to", dest="end", type=float, metavar="T", help="last sim second replayed")
    s.add_argument(
        "--onto-live",
        action="store_true",
        help="publish even onto a running system (replayed commands reach its modules)",
    )
    s.set_defaults(handler=replay)


def replay(args: argparse.Namespace) -> int:
    from rhino_cli.replay import replay as run_replay
    from tcx import keys

    pattern = args.keys or keys.ALL
    return run_replay(args.file, args.speed, pattern, args.start, args.end, args.onto_live)
