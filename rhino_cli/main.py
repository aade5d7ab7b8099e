"""`rhino`: the command line of the Rhino SRC (DESIGN.md §7)."""

from __future__ import annotations

import argparse
import sys

from rhino_cli import mail_cmd, nl_cmd


def _positive(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0 < value <= 1000:
        raise argparse.ArgumentTypeError("must be in (0, 1000]")
    return value


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rhino", description="Rhino's plan-based controller over Eclipse Zenoh.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")

    s = sub.add_parser("up", help="start world + modules under supervisord")
    s.add_argument(
        "--speed",
        type=_positive,
        help="sim seconds per wall second (a ceiling; default: the scenario's, else 10)",
    )
    s.add_argument("--scenario", help="scenario file for the world (see scenarios/)")
    s.add_argument("--seed", type=int, help="seed of world noise and sampled events")
    s.add_argument("--inproc", action="store_true", help="host all modules in one process (fast tests)")
    s.add_argument("--timeout", type=float, default=20.0, help="seconds to wait for every module to be alive")

    sub.add_parser("down", help="stop everything rhino up started")

    s = sub.add_parser("status", help="state of every module")
    s.add_argument("--json", action="store_true")

    s = sub.add_parser("kill", help="fault injection: SIGKILL a module")
    s.add_argument("module")
    s.add_argument("--signal", default="KILL", choices=["KILL", "STOP", "CONT", "TERM"])

    s = sub.add_parser(
        "chaos",
        help="fault injection: kill random modules at random sim times (Ctrl-C stops)",
        description="Kill random modules of a running system (`rhino up`) one at a time: about RATE "
        "kills per sim minute (gaps uniform in 0.5-1.5 x 60/RATE sim s), victims in shuffled turns, "
        "each kill only after the last victim is back. Never the world, the router or the mail stub; "
        "the HLI only with SIGKILL. The HLI restarts them; the SRC's trace shows module-down / module-up.",
    )
    s.add_argument(
        "--rate", type=_positive, required=True, help="kills per sim minute (3 = about one every 20 sim s)"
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

    s = sub.add_parser("world", help="exogenous events in the world")
    wsub = s.add_subparsers(dest="world_command", required=True, metavar="EVENT")
    d = wsub.add_parser("door", help="a person moves a door")
    d.add_argument("room")
    d.add_argument("state", choices=["open", "close"])

    s = sub.add_parser(
        "drive", help="drive the robot along a route of map places (demo of the functional layer)"
    )
    s.add_argument("places", nargs="*", default=["A-117", "hallway-east", "parking"])

    s = sub.add_parser("run", help="run a scenario headless to its end and print the result")
    s.add_argument("scenario")
    s.add_argument("--speed", type=_positive, help="sim seconds per wall second (default: the scenario's)")
    s.add_argument("--seed", type=int)
    s.add_argument("--json", action="store_true", help="print only the result JSON on stdout")
    s.add_argument("--inproc", action="store_true", help="host all modules in one process")

    s = sub.add_parser("request", help="give the running SRC a delivery request")
    s.add_argument("item")
    s.add_argument("to", help="destination (furniture, place, room or person)")
    s.add_argument("--at", required=True, help="where the item lies now (furniture)")
    s.add_argument("--before", help="deadline, time of day HH:MM")

    for name, text in (
        ("trace", "the SRC's event trace"),
        ("fluents", "the SRC's fluents"),
        ("plan", "the running plan as RPL text"),
        ("tasks", "the SRC's task tree with statuses"),
    ):
        s = sub.add_parser(name, help=text)
        s.add_argument("--json", action="store_true")

    s = sub.add_parser("console", help="operator console (TUI): map, modules, fluents, plan, events; q quits")
    s.add_argument("--duration", type=float, help="close after this many seconds")

    s = sub.add_parser("bus", help="bus introspection")
    bsub = s.add_subparsers(dest="bus_command", required=True, metavar="VERB")
    b = bsub.add_parser("list", help="alive modules and the keys seen")
    b.add_argument("--duration", type=float, default=1.0)
    b = bsub.add_parser("echo", help="print messages on KEY")
    b.add_argument("key")
    b.add_argument("--count", type=int)
    b.add_argument("--timeout", type=float)
    b = bsub.add_parser("hz", help="message rate on KEY")
    b.add_argument("key")
    b.add_argument("--duration", type=float, default=2.0)
    b = bsub.add_parser("call", help="call a service: KEY JSON-ARGS")
    b.add_argument("key")
    b.add_argument("args", nargs="?", default="{}")
    b.add_argument("--timeout", type=float, default=3.0)
    mail_cmd.add_parser(sub)
    nl_cmd.add_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from rhino_cli import bus_tools, launch

    if args.command == "up":
        return launch.up(args.speed, args.scenario, args.seed, args.inproc, args.timeout)
    if args.command == "down":
        return launch.down()
    if args.command == "status":
        return launch.status(args.json)
    if args.command == "kill":
        return launch.kill(args.module, args.signal)
    if args.command == "chaos":
        from rhino_cli.chaos import chaos_main

        return chaos_main(
            args.rate, args.modules, args.signal, args.duration, args.count, args.seed, args.json
        )
    if args.command == "world":
        import json

        return bus_tools.call(
            "rhino/world/srv/door", json.dumps({"room": args.room, "state": args.state}), 3.0
        )
    if args.command == "drive":
        from rhino_cli.drive import drive

        return drive(args.places)
    if args.command == "run":
        from rhino_cli.run import run

        return run(args.scenario, args.speed, args.json, args.seed, args.inproc)
    if args.command == "request":
        import json

        req = {
            "item": args.item,
            "to": args.to,
            "at": args.at,
            **({"before": args.before} if args.before else {}),
        }
        return bus_tools.call("rhino/src_agent/srv/request", json.dumps(req), 5.0)
    if args.command in ("trace", "fluents", "plan", "tasks"):
        from rhino_cli.src_views import show

        return show(args.command, args.json)
    if args.command == "console":
        from rhino_cli.console import console

        return console(args.duration)
    if args.command == "mail":
        return mail_cmd.run(args)
    if args.command == "nl":
        return nl_cmd.run(args)
    if args.command == "bus":
        if args.bus_command == "list":
            return bus_tools.list_keys(args.duration)
        if args.bus_command == "echo":
            return bus_tools.echo(args.key, args.count, args.timeout)
        if args.bus_command == "hz":
            return bus_tools.hz(args.key, args.duration)
        return bus_tools.call(args.key, args.args, args.timeout)
    return 2


if __name__ == "__main__":
    sys.exit(main())
