"""`rhino up | down | status | kill`: their parsers and handlers; the work is `rhino_cli.launch`'s.

`launch` imports the bus and supervisord's client, so the handlers import it only when they run.
"""

from __future__ import annotations

import argparse

from rhino_cli.argtypes import positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("up", help="start world + modules under supervisord")
    s.add_argument(
        "--speed",
        type=positive,
        help="sim seconds per wall second (a ceiling; default: the scenario's, else 10)",
    )
    s.add_argument("--scenario", help="scenario file for the world (see scenarios/)")
    s.add_argument(
        "--map",
        metavar="NAME",
        help="the map every module runs on (maps/NAME.yaml; default: the scenario's, else a-wing)",
    )
    s.add_argument("--seed", type=int, help="seed of world noise and sampled events")
    s.add_argument("--inproc", action="store_true", help="host all modules in one process (fast tests)")
    s.add_argument(
        "--record",
        nargs="?",
        const="recording.mcap",
        metavar="FILE",
        help="record the bus to MCAP (default FILE: recording.mcap; `rhino replay`, `rhino report`)",
    )
    s.add_argument(
        "--secure",
        action="store_true",
        help="on the authenticated, authorised bus: TLS, mutual TLS, access control by role "
        "(certificates from `rhino certs init`; docs/security.md)",
    )
    s.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for every module to be alive")
    s.set_defaults(handler=up)

    s = sub.add_parser("down", help="stop everything rhino up started")
    s.set_defaults(handler=down)

    s = sub.add_parser("status", help="state of every module")
    s.add_argument("--json", action="store_true")
    s.set_defaults(handler=status)

    s = sub.add_parser("kill", help="fault injection: SIGKILL one or more modules")
    s.add_argument("module", nargs="+", help="module names (`rhino status` lists them)")
    s.add_argument("--signal", default="KILL", choices=["KILL", "STOP", "CONT", "TERM"])
    s.set_defaults(handler=kill)


def up(args: argparse.Namespace) -> int:
    import os

    from rhino_cli import launch

    if args.record:  # read by `launch.up`, as `rhino run --record` sets it
        os.environ["RHINO_RECORD"] = args.record

    return launch.up(args.speed, args.scenario, args.seed, args.inproc, args.timeout, args.map, args.secure)


def down(args: argparse.Namespace) -> int:
    from rhino_cli import launch

    return launch.down()


def status(args: argparse.Namespace) -> int:
    from rhino_cli import launch

    return launch.status(args.json)


def kill(args: argparse.Namespace) -> int:
    from rhino_cli import launch

    return max(launch.kill(m, args.signal) for m in args.module)
