"""What the operator can do from the console, each exactly as its command line does it.

Killing a module, moving a door, giving a request and sending a mail are `rhino kill`,
`rhino world door`, `rhino request` and `rhino mail send`: parsed by those commands' own
parsers and run by their own handlers in this process, their output caught and handed back as
one `Outcome`. Restarting has no command: a module the HLI still looks after gets SIGTERM (a
clean exit, whose lost liveliness the HLI answers with its own restart and reconnection); one
the HLI has given up on (`failed`) is stopped and started through supervisord, which is how an
operator intervenes. Pausing is the world's `srv/pause`. These block (a bus round trip, an
XML-RPC call): the screen runs them on a worker thread.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shlex
import signal
import threading
import xmlrpc.client
from dataclasses import dataclass

from rhino_cli import launch_cmd, mail_cmd, paths, request_cmd, world_cmd
from tcx import keys
from tcx.bus import Bus, Unavailable
from tcx.supervisor import Supervisor, SupervisorDown

COMMANDS = (launch_cmd, world_cmd, request_cmd, mail_cmd)  # the commands the console runs
_CAPTURE = threading.Lock()  # stdout and stderr are the process's: one command at a time


@dataclass(frozen=True)
class Outcome:
    ok: bool
    text: str


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="rhino")
    sub = p.add_subparsers(dest="command", required=True)
    for command in COMMANDS:
        command.register(sub)
    return p


def _summary(out: str, err: str) -> str:
    """One line of what a command printed: a service's JSON reply by its error or its data."""
    try:
        reply = json.loads(out)
    except ValueError:
        reply = None
    if isinstance(reply, dict) and "ok" in reply:
        out = reply["error"] if not reply["ok"] else json.dumps(reply.get("data"), separators=(",", ":"))
    return " ".join(f"{err} {out}".split())[:300]


def cli(*argv: str) -> Outcome:
    """`rhino ARGV` run here by the command's own parser and handler."""
    out, err = io.StringIO(), io.StringIO()
    with _CAPTURE, contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            args = _parser().parse_args(list(argv))
            rc = args.handler(args)
        except SystemExit as exc:  # argparse's verdict on the arguments
            rc = exc.code if isinstance(exc.code, int) else 2
    text = _summary(out.getvalue(), err.getvalue())
    return Outcome(rc == 0, f"rhino {shlex.join(argv)}: {text or ('done' if rc == 0 else f'exit {rc}')}")


def cli_with(verb: list[str], rest: str) -> Outcome:
    """A command whose arguments the operator typed (`rest`, split as a shell would)."""
    try:
        return cli(*verb, *shlex.split(rest))
    except ValueError as exc:  # unbalanced quotes
        return Outcome(False, f"rhino {' '.join(verb)}: {exc}")


def kill(module: str) -> Outcome:
    return cli("kill", module)


def door(room: str, state: str) -> Outcome:
    return cli("world", "door", room, state)


def toggled(believed: str | None) -> str:
    """The move that changes a door the robot believes `believed`: an open one is closed."""
    return "close" if believed == "open" else "open"


def restart(module: str, hli_state: str) -> Outcome:
    """Restart a module: through the HLI (SIGTERM) unless the HLI has given it up."""
    try:
        sup = Supervisor(paths.run_dir())
        pid = sup.process(module)["pid"]
        if pid and hli_state != "failed":
            os.kill(pid, signal.SIGTERM)
            return Outcome(True, f"restart {module}: SIGTERM to pid {pid}, the HLI starts it again")
        if pid:
            sup.stop(module)
        sup.start(module, False)
        return Outcome(True, f"restart {module}: started again through supervisord")
    except (SupervisorDown, OSError, xmlrpc.client.Fault) as exc:
        return Outcome(False, f"restart {module}: {exc}")


def pause(bus: Bus, paused: bool) -> Outcome:
    """Stop or run sim time (the world's pause service)."""
    what = "pause" if paused else "resume"
    try:
        reply = bus.call(keys.srv("world", "pause"), {"paused": paused}, timeout=3.0)
    except Unavailable as exc:
        return Outcome(False, f"{what}: {exc}")
    return Outcome(
        reply.ok, f"{what}: sim time {'stopped' if paused else 'runs'}" if reply.ok else reply.error
    )
