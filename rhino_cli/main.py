"""`rhino`: the command line of the Rhino SRC (DESIGN.md §7).

Each command module's `register(subparsers)` adds its parser(s) and sets `handler`, a function of
the parsed arguments that returns the exit code; `main` parses and calls it. The command modules
import only argparse (and maildrop): what a command runs on (zenoh, rich, the world, the SRC) its
handler imports when it runs, so `rhino --help` and a typo stay fast.
"""

from __future__ import annotations

import argparse
import sys

from rhino_cli import (
    batch_cmd,
    bus_cmd,
    certs_cmd,
    chaos_cmd,
    console_cmd,
    drive_cmd,
    foxglove_cmd,
    launch_cmd,
    learn_cmd,
    mail_cmd,
    nl_cmd,
    project_cmd,
    recording_cmd,
    replay_cmd,
    report_cmd,
    request_cmd,
    run_cmd,
    tours_cmd,
    views_cmd,
    world_cmd,
)

# in the order `rhino --help` lists them
COMMANDS = (
    launch_cmd,  # up, down, status, kill
    chaos_cmd,
    world_cmd,
    drive_cmd,
    run_cmd,
    replay_cmd,
    recording_cmd,
    report_cmd,
    batch_cmd,
    project_cmd,  # project, calibrate
    learn_cmd,  # learn nav
    tours_cmd,  # tours stats
    request_cmd,
    views_cmd,  # trace, fluents, plan, tasks
    console_cmd,
    foxglove_cmd,
    bus_cmd,
    mail_cmd,
    nl_cmd,
    certs_cmd,  # certs init, rotate, show
)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rhino", description="Rhino's plan-based controller over Eclipse Zenoh.")
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in COMMANDS:
        command.register(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    return args.handler(args)


if __name__ == "__main__":
    sys.exit(main())
