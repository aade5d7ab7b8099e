"""`rhino bus list | echo KEY | hz KEY | call KEY JSON`: their parsers and handlers; the work is
`rhino_cli.bus_tools`'s (zenoh, imported when a verb runs)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("bus", help="bus introspection")
    bsub = s.add_subparsers(dest="bus_command", required=True, metavar="VERB")
    b = bsub.add_parser("list", help="alive modules and the keys seen")
    b.add_argument("--duration", type=float, default=1.0)
    b.set_defaults(handler=list_keys)
    b = bsub.add_parser("echo", help="print messages on KEY")
    b.add_argument("key")
    b.add_argument("--count", type=int)
    b.add_argument("--timeout", type=float)
    b.set_defaults(handler=echo)
    b = bsub.add_parser("hz", help="message rate on KEY")
    b.add_argument("key")
    b.add_argument("--duration", type=float, default=2.0)
    b.set_defaults(handler=hz)
    b = bsub.add_parser("call", help="call a service: KEY JSON-ARGS")
    b.add_argument("key")
    b.add_argument("args", nargs="?", default="{}")
    b.add_argument("--timeout", type=float, default=3.0)
    b.set_defaults(handler=call)


def list_keys(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools

    return bus_tools.list_keys(args.duration)


def echo(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools

    return bus_tools.echo(args.key, args.count, args.timeout)


def hz(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools

    return bus_tools.hz(args.key, args.duration)


def call(args: argparse.Namespace) -> int:
    from rhino_cli import bus_tools

    return bus_tools.call(args.key, args.args, args.timeout)
