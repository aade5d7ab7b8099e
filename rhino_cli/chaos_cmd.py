"""`rhino chaos`: its parser and handler; the work is `rhino_cli.chaos`'s (imported when it runs)."""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "chaos",
        help="fault injection: kill random modules at random sim times (Ctrl-C stops)",
        description="Kill random modules of a running system (`rhino up`) one at a time: about RATE "
        "kills per sim minute (gaps uniform in 0.5-1.5 x 60/RATE sim s), victims in shuffled turns, "
        "each kill only after the last victim is back. Never the world, the router or the mail stub; "
        "the HLI only with SIGKILL. The HLI restarts them; the SRC's trace shows module-down / module-up.",
    )
    s.add_argument(
        "--rate", type=positive, required=True, help="kills per sim minute (3 = about one every 20 sim s)"
    )
    s.add_argument(
        "--modules", help="comma-separated victims (default: every module the HLI watches, and the HLI)"
    )
    s.add_argument(
        "--signal",
        default="KILL",
        choices=["KILL", "STOP", "mixed"],
        help="SIGKILL (crash), SIGSTOP (hang) or either at random",
    )
    s.add_argument(
        "--duration",
        type=float,
        help="sim seconds to go on for (default: until Ctrl-C or the system goes down)",
    )
    s.add_argument("--count", type=int, help="stop after this many kills")
    s.add_argument("--seed", type=int, help="seed of the times, victims and signals")
    s.add_argument(
        "--json",
        action="store_true",
        help="print the summary (every kill, how long each victim took to come back) as JSON",
    )
    s.set_defaults(handler=chaos)


def chaos(args: argparse.Namespace) -> int:
    from rhino_cli.chaos import chaos_main

    return chaos_main(args.rate, args.modules, args.signal, args.duration, args.count, args.seed, args.json)
