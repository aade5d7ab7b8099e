"""`rhino`'s parser: every command of README's "Using it" picks its handler with the values it
parses; help exits 0; bad arguments exit 2 with argparse's message, word for word as before the
commands registered themselves; each handler calls what the command always called; and
`rhino --help` imports nothing heavy (no zenoh, rich, world or SRC)."""

from __future__ import annotations

import argparse
import json
import re
import shlex
import subprocess
import sys
from collections.abc import Callable, Iterator
from typing import Any

import pytest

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
from rhino_cli.main import build_parser, main
from rhino_cli.paths import ROOT

SCENARIO = "scenarios/fig-1-3-b.yaml"
UP = {"speed": None, "scenario": None, "map": None, "seed": None, "inproc": False, "record": None}
UP |= {"timeout": 20.0, "secure": False}
RUN = {
    "scenario": SCENARIO,
    "speed": None,
    "seed": None,
    "json": False,
    "inproc": False,
    "secure": False,
    "no_strategic": False,
    "plans": None,
    "no_learned": False,
    "record": None,
    "report": None,
}
LEARN = {"learn_command": "nav", "revisions": 4, "runs": 7, "speed": 20.0, "seed": 0, "plans": None}
LEARN |= {"plot": None, "json": False}
BATCH: dict[str, Any] = {
    **{"seeds": [0], "workers": None, "scheduler": None, "out": None, "resume": False, "speed": None},
    **{"variant": None, "timeout": None, "project": False, "chaos": None, "by": "both", "plot": None},
}
CHAOS = {"rate": 3.0, "modules": None, "signal": "KILL", "duration": None, "count": None, "seed": None}
NL = {"nl_command": "parse", "text": "Forget the green book", "sender": "wolfram", "subject": "", "date": ""}
NL |= {"map": "a-wing"}
REPLAY = {"file": "run.mcap", "speed": None, "keys": None, "start": None, "end": None}
REPLAY |= {"onto_live": False}
QUERY = '{"query": "select d where d.category = desk"}'

# README's "Using it" block, its [options] spelled out: argv, handler, every other parsed value
EXAMPLES: list[tuple[str | list[str], Callable[[argparse.Namespace], int], dict[str, Any]]] = [
    (f"run {SCENARIO}", run_cmd.run, RUN),
    (f"run {SCENARIO} --speed 20 --json", run_cmd.run, RUN | {"speed": 20.0, "json": True}),
    (f"run {SCENARIO} --seed 3 --inproc", run_cmd.run, RUN | {"seed": 3, "inproc": True}),
    (f"run {SCENARIO} --secure", run_cmd.run, RUN | {"secure": True}),
    (f"run {SCENARIO} --no-strategic", run_cmd.run, RUN | {"no_strategic": True}),
    (f"run {SCENARIO} --plans data/nav-plans.json", run_cmd.run, RUN | {"plans": "data/nav-plans.json"}),
    (f"run {SCENARIO} --no-learned", run_cmd.run, RUN | {"no_learned": True}),
    (
        "learn nav --from nobody-desk --to michael-desk --json",
        learn_cmd.learn_nav,
        LEARN | {"start": "nobody-desk", "goal": "michael-desk", "json": True},
    ),
    (
        "learn nav --from wolfram-desk --to jan-desk --revisions 2 --runs 5 --plot learn.png",
        learn_cmd.learn_nav,
        LEARN | {"start": "wolfram-desk", "goal": "jan-desk", "revisions": 2, "runs": 5, "plot": "learn.png"},
    ),
    ("learn show", learn_cmd.learn_show, {"learn_command": "show", "plans": None}),
    ("tours stats", tours_cmd.stats, {"tours_command": "stats", "db": None, "json": False}),
    (
        "tours stats --db t.sqlite --json",
        tours_cmd.stats,
        {"tours_command": "stats", "db": "t.sqlite", "json": True},
    ),
    (
        f"run {SCENARIO} --record run.mcap --report report.html",
        run_cmd.run,
        RUN | {"record": "run.mcap", "report": "report.html"},
    ),
    ("up", launch_cmd.up, UP),
    ("up --map museum", launch_cmd.up, UP | {"map": "museum"}),
    ("up --record", launch_cmd.up, UP | {"record": "recording.mcap"}),
    ("up --record r.mcap", launch_cmd.up, UP | {"record": "r.mcap"}),
    ("replay run.mcap", replay_cmd.replay, REPLAY),
    (
        "replay run.mcap --speed 4 --keys 'rhino/localization/**' --from 10 --to 60 --onto-live",
        replay_cmd.replay,
        REPLAY
        | {"speed": 4.0, "keys": "rhino/localization/**", "start": 10.0, "end": 60.0}
        | {"onto_live": True},
    ),
    (
        "recording info run.mcap --json",
        recording_cmd.show_info,
        {"recording_command": "info", "file": "run.mcap", "json": True},
    ),
    ("report run.mcap", report_cmd.report, {"source": "run.mcap", "output": "report.html", "png": None}),
    (
        "report run.mcap -o report.html --png report.png",
        report_cmd.report,
        {"source": "run.mcap", "output": "report.html", "png": "report.png"},
    ),
    ("foxglove", foxglove_cmd.run, {"port": 8765, "host": "127.0.0.1"}),
    ("foxglove --port 8765", foxglove_cmd.run, {"port": 8765, "host": "127.0.0.1"}),
    (
        f"up --speed 5 --scenario {SCENARIO} --seed 7 --inproc",
        launch_cmd.up,
        UP | {"speed": 5.0, "scenario": SCENARIO, "seed": 7, "inproc": True},
    ),
    ("up --timeout 30", launch_cmd.up, UP | {"timeout": 30.0}),
    ("up --secure", launch_cmd.up, UP | {"secure": True}),
    ("status", launch_cmd.status, {"json": False}),
    ("status --json", launch_cmd.status, {"json": True}),
    (
        "request red-letter michael-desk --at meeting-table",
        request_cmd.request,
        {"item": "red-letter", "to": "michael-desk", "at": "meeting-table", "before": None, "find": None},
    ),
    (
        "request red-letter hanno-desk --find A-120:next-to:michael-desk:0.6 --find A-111:0.3",
        request_cmd.request,
        {
            "item": "red-letter",
            "to": "hanno-desk",
            "at": None,
            "before": None,
            "find": [
                {"room": "A-120", "relation": "next-to", "landmark": "michael-desk", "p": 0.6},
                {"room": "A-111", "relation": "in", "landmark": None, "p": 0.3},
            ],
        },
    ),
    (
        "request red-letter michael-desk --at meeting-table --before 12:30",
        request_cmd.request,
        {"item": "red-letter", "to": "michael-desk", "at": "meeting-table", "before": "12:30", "find": None},
    ),
    (
        [
            "mail",
            "send",
            "--from",
            "wolfram",
            "--subject",
            "Delivery",
            "Bring the red letter on the meeting table to Michael's desk",
        ],
        mail_cmd.run,
        {
            "mail_command": "send",
            "sender": "wolfram",
            "subject": "Delivery",
            "to": "rhino",
            "in_reply_to": "",
            "body": "Bring the red letter on the meeting table to Michael's desk",
        },
    ),
    ("mail inbox wolfram", mail_cmd.run, {"mail_command": "inbox", "address": "wolfram", "json": False}),
    (
        "mail inbox wolfram --json",
        mail_cmd.run,
        {"mail_command": "inbox", "address": "wolfram", "json": True},
    ),
    ("mail refused", mail_cmd.run, {"mail_command": "refused", "address": "rhino", "json": False}),
    (
        "mail refused rhino --json",
        mail_cmd.run,
        {"mail_command": "refused", "address": "rhino", "json": True},
    ),
    ("nl parse 'Forget the green book' --from wolfram", nl_cmd.run, NL | {"json": False}),
    ("nl parse 'Forget the green book' --from wolfram --json", nl_cmd.run, NL | {"json": True}),
    ("console", console_cmd.console, {"duration": None, "replay": None}),
    ("console --duration 2.5", console_cmd.console, {"duration": 2.5, "replay": None}),
    ("console --replay run.mcap", console_cmd.console, {"duration": None, "replay": "run.mcap"}),
    ("trace", views_cmd.show, {"json": False}),
    ("fluents", views_cmd.show, {"json": False}),
    ("plan", views_cmd.show, {"json": False}),
    ("tasks --json", views_cmd.show, {"json": True}),
    (
        "world door A-120 close",
        world_cmd.door,
        {"world_command": "door", "room": "A-120", "state": "close"},
    ),
    ("kill colli", launch_cmd.kill, {"module": ["colli"], "signal": "KILL"}),
    ("kill colli --signal STOP", launch_cmd.kill, {"module": ["colli"], "signal": "STOP"}),
    ("kill colli planner", launch_cmd.kill, {"module": ["colli", "planner"], "signal": "KILL"}),
    ("chaos --rate 3", chaos_cmd.chaos, CHAOS | {"json": False}),
    (
        "chaos --rate 3 --modules a,b --signal mixed --duration 60 --count 2 --seed 1 --json",
        chaos_cmd.chaos,
        CHAOS | {"modules": "a,b", "signal": "mixed", "duration": 60.0, "count": 2, "seed": 1, "json": True},
    ),
    ("drive A-117 hallway-east parking", drive_cmd.drive, {"places": ["A-117", "hallway-east", "parking"]}),
    ("drive", drive_cmd.drive, {"places": ["A-117", "hallway-east", "parking"]}),
    ("drive parking", drive_cmd.drive, {"places": ["parking"]}),
    ("bus list", bus_cmd.list_keys, {"bus_command": "list", "duration": 1.0}),
    (
        "bus echo rhino/clock --count 3",
        bus_cmd.echo,
        {"bus_command": "echo", "key": "rhino/clock", "count": 3, "timeout": None},
    ),
    ("bus hz rhino/clock", bus_cmd.hz, {"bus_command": "hz", "key": "rhino/clock", "duration": 2.0}),
    (
        ["bus", "call", "rhino/map_server/srv/query", QUERY],
        bus_cmd.call,
        {"bus_command": "call", "key": "rhino/map_server/srv/query", "args": QUERY, "timeout": 3.0},
    ),
    (
        "bus call rhino/src_agent/srv/plan",
        bus_cmd.call,
        {"bus_command": "call", "key": "rhino/src_agent/srv/plan", "args": "{}", "timeout": 3.0},
    ),
    (
        "batch a.yaml b.yaml --seeds 0-4 --workers 2 --out r.jsonl",
        batch_cmd.run,
        BATCH | {"scenarios": ["a.yaml", "b.yaml"], "seeds": [0, 1, 2, 3, 4], "out": "r.jsonl", "workers": 2},
    ),
    (
        "batch a.yaml --variant fcfs:RHINO_SRC_ADAPTIVE=false --resume --chaos 3 --timeout 600 --speed 20",
        batch_cmd.run,
        BATCH
        | {
            "scenarios": ["a.yaml"],
            "variant": ["fcfs:RHINO_SRC_ADAPTIVE=false"],
            "resume": True,
            "chaos": 3.0,
            "timeout": 600.0,
            "speed": 20.0,
        },
    ),
    (
        "batch summarise r.jsonl --by variant --plot r.png",
        batch_cmd.run,
        BATCH | {"scenarios": ["summarise", "r.jsonl"], "by": "variant", "plot": "r.png"},
    ),
    (
        "project scenarios/fig-1-3-b.yaml --n 200 --seed 3 --json --timeline-png t.png",
        project_cmd.project,
        {
            "scenario": "scenarios/fig-1-3-b.yaml",
            "n": 200,
            "seed": 3,
            "json": True,
            "timeline_png": "t.png",
            "horizon": 1800.0,
            "timeline": False,
            "workers": 1,
            "scheduler": None,
        },
    ),
    (
        "calibrate a.jsonl b.json --out c.yaml",
        project_cmd.calibrate,
        {"runs": ["a.jsonl", "b.json"], "out": "c.yaml", "map": "a-wing"},
    ),
    ("down", launch_cmd.down, {}),
    ("certs init", certs_cmd.init, {"certs_command": "init", "dir": None, "days": 365, "force": False}),
    (
        "certs init --dir d --days 30 --force",
        certs_cmd.init,
        {"certs_command": "init", "dir": "d", "days": 30, "force": True},
    ),
    ("certs rotate", certs_cmd.rotate, {"certs_command": "rotate", "dir": None, "role": None, "days": 365}),
    (
        "certs rotate --role robot",
        certs_cmd.rotate,
        {"certs_command": "rotate", "dir": None, "role": "robot", "days": 365},
    ),
    ("certs show --json", certs_cmd.show, {"certs_command": "show", "dir": None, "json": True}),
]


def _argv(example: str | list[str]) -> list[str]:
    return shlex.split(example) if isinstance(example, str) else example


def _verbs(parser: argparse.ArgumentParser, path: tuple[str, ...] = ()) -> Iterator[tuple[str, ...]]:
    """Every command and verb path of the parser: ("up",), ..., ("bus",), ("bus", "list"), ..."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield (*path, name)
                yield from _verbs(sub, (*path, name))


COMMANDS = sorted(_verbs(build_parser()))


@pytest.fixture(autouse=True)
def _columns(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("COLUMNS", "80")  # argparse wraps usage and help to the terminal's width


@pytest.mark.parametrize(("example", "handler", "values"), EXAMPLES, ids=lambda e: str(e)[:60])
def test_readme_example_picks_its_handler_and_values(
    example: str | list[str], handler: Callable[[argparse.Namespace], int], values: dict[str, Any]
) -> None:
    argv = _argv(example)
    assert vars(build_parser().parse_args(argv)) == {"command": argv[0], "handler": handler, **values}


def test_every_command_has_an_example_and_readme_shows_every_example_command() -> None:
    examples = {_argv(e)[0] for e, _h, _v in EXAMPLES}
    assert examples == {path[0] for path in COMMANDS}
    readme = (ROOT / "README.md").read_text()
    block = readme.split("## Using it", 1)[1].split("```bash\n", 1)[1].split("```", 1)[0]
    shown = [line.split()[1] for line in block.splitlines() if line.startswith(".venv/bin/rhino ")]
    assert shown and set(shown) <= examples, set(shown) - examples


def test_every_leaf_parser_has_a_handler() -> None:
    """A parse that succeeds ends at a leaf (world, bus, mail, nl and learn require their verb), and the
    leaf or its command (mail) sets the handler."""

    def leaves(parser: argparse.ArgumentParser, path: str, handler: Any) -> Iterator[tuple[str, Any]]:
        handler = parser.get_default("handler") or handler
        subs = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        if not subs:
            yield path, handler
        for action in subs:
            assert action.required, path
            for name, sub in action.choices.items():
                yield from leaves(sub, f"{path} {name}", handler)

    found = dict(leaves(build_parser(), "rhino", None))
    assert (
        len(found) == 36
    )  # 19 commands without verbs; world has 1 verb, bus 4, mail 3, nl 1, learn 2, recording 1, tours 2,
    # certs 3
    assert all(callable(handler) for handler in found.values()), found


TOP_HELP = """\
usage: rhino [-h] COMMAND ...

Rhino's plan-based controller over Eclipse Zenoh.

positional arguments:
  COMMAND
    up        start world + modules under supervisord
    down      stop everything rhino up started
    status    state of every module
    kill      fault injection: SIGKILL one or more modules
    chaos     fault injection: kill random modules at random sim times (Ctrl-C
              stops)
    world     exogenous events in the world
    drive     drive the robot along a route of map places (demo of the
              functional layer)
    run       run a scenario headless to its end and print the result
    replay    publish an MCAP recording onto a bus of its own, at its sim
              times
    recording
              inspect MCAP recordings made with --record
    report    a run report (one HTML file with pictures) from a recording or a
              result JSON
    batch     run many isolated scenario runs in parallel on dask.distributed;
              `batch summarise FILE`
    project   predict what the SRC's plan for a scenario will do (PHAM
              projection, book ch. 4)
    calibrate
              fit the projector's models from real runs (`rhino run --json` /
              `rhino batch` results)
    learn     XFRMLEARN: learn navigation plans from the robot's own runs
    tours     museum tours (MINERVA, book §6.2): the learned travel times
    request   give the running SRC a delivery request (or a search with
              --find)
    trace     the SRC's event trace
    fluents   the SRC's fluents
    plan      the running plan as RPL text
    tasks     the SRC's task tree with statuses
    console   operator console (TUI): map, modules, fluents, plan, events,
              actions; q quits
    foxglove  serve the bus (live or a replay) to the Foxglove app
    bus       bus introspection
    mail      mail to and from the robot through the SMTP stub
    nl        natural-language interpretation of mail (in-process)
    certs     certificates of the secure bus (TLS, mTLS): a CA and one per
              role

options:
  -h, --help  show this help message and exit
"""


def _exit(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int | str | None, str, str]:
    with pytest.raises(SystemExit) as exc:
        main(argv)
    out, err = capsys.readouterr()
    return exc.value.code, out, err


def test_help_lists_the_commands_in_order(capsys: pytest.CaptureFixture[str]) -> None:
    assert _exit(["--help"], capsys) == (0, TOP_HELP, "")
    assert _exit(["-h"], capsys) == (0, TOP_HELP, "")


@pytest.mark.parametrize("path", COMMANDS, ids=" ".join)
def test_command_help_exits_0(path: tuple[str, ...], capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = _exit([*path, "--help"], capsys)
    assert (code, err) == (0, "") and out.startswith(f"usage: rhino {' '.join(path)} [-h]")


CHOICES = (
    "'up', 'down', 'status', 'kill', 'chaos', 'world', 'drive', 'run', 'replay', 'recording', 'report', "
)
CHOICES += "'batch', 'project', 'calibrate', 'learn', 'tours', 'request', 'trace', 'fluents', "
CHOICES += "'plan', 'tasks', 'console', 'foxglove', 'bus', 'mail', 'nl', 'certs'"
UP_USAGE = """\
usage: rhino up [-h] [--speed SPEED] [--scenario SCENARIO] [--map NAME]
                [--seed SEED] [--inproc] [--record [FILE]] [--secure]
                [--timeout TIMEOUT]
"""
CHAOS_USAGE = """\
usage: rhino chaos [-h] --rate RATE [--modules MODULES]
                   [--signal {KILL,STOP,mixed}] [--duration DURATION]
                   [--count COUNT] [--seed SEED] [--json]
"""
RUN_USAGE = """\
usage: rhino run [-h] [--speed SPEED] [--seed SEED] [--json] [--inproc]
                 [--secure] [--no-strategic] [--plans FILE | --no-learned]
                 [--record FILE] [--report FILE]
                 scenario
"""

# recorded from the if-chain `rhino` (before the commands registered themselves), COLUMNS=80
LEARN_USAGE = """\
usage: rhino learn nav [-h] --from PLACE --to PLACE [--revisions REVISIONS]
                       [--runs RUNS] [--speed SPEED] [--seed SEED]
                       [--plans FILE] [--plot FILE] [--json]
"""
BAD = [
    (
        "learn nav --from a --to b --runs 1",
        LEARN_USAGE + "rhino learn nav: error: argument --runs: must be from 2 to 50\n",
    ),
    (
        "learn nav --from a --to b --revisions x",
        LEARN_USAGE + "rhino learn nav: error: argument --revisions: not a whole number: 'x'\n",
    ),
    (
        "frobnicate",
        f"usage: rhino [-h] COMMAND ...\nrhino: error: argument COMMAND: invalid choice: "
        f"'frobnicate' (choose from {CHOICES})\n",
    ),
    ("", "usage: rhino [-h] COMMAND ...\nrhino: error: the following arguments are required: COMMAND\n"),
    ("up --speed 0", UP_USAGE + "rhino up: error: argument --speed: must be in (0, 1000]\n"),
    ("up --speed abc", UP_USAGE + "rhino up: error: argument --speed: not a number: 'abc'\n"),
    ("up --speed 1001", UP_USAGE + "rhino up: error: argument --speed: must be in (0, 1000]\n"),
    ("up --seed x", UP_USAGE + "rhino up: error: argument --seed: invalid int value: 'x'\n"),
    ("run x.yaml --speed 0", RUN_USAGE + "rhino run: error: argument --speed: must be in (0, 1000]\n"),
    ("chaos --rate 0", CHAOS_USAGE + "rhino chaos: error: argument --rate: must be in (0, 1000]\n"),
    ("chaos", CHAOS_USAGE + "rhino chaos: error: the following arguments are required: --rate\n"),
    (
        "kill",
        "usage: rhino kill [-h] [--signal {KILL,STOP,CONT,TERM}] module [module ...]\n"
        "rhino kill: error: the following arguments are required: module\n",
    ),
    (
        "world door A-120 wobble",
        "usage: rhino world door [-h] room {open,close}\n"
        "rhino world door: error: argument state: invalid choice: 'wobble' (choose from 'open', 'close')\n",
    ),
    (
        "world window",
        "usage: rhino world [-h] EVENT ...\n"
        "rhino world: error: argument EVENT: invalid choice: 'window' (choose from 'door')\n",
    ),
    (
        "request red-letter michael-desk",
        "usage: rhino request [-h] (--at AT | --find ROOM[:RELATION:LANDMARK]:P)\n"
        "                     [--before BEFORE]\n"
        "                     item to\n"
        "rhino request: error: one of the arguments --at --find is required\n",
    ),
    (
        "request red-letter michael-desk --find A-120:1.5",
        "usage: rhino request [-h] (--at AT | --find ROOM[:RELATION:LANDMARK]:P)\n"
        "                     [--before BEFORE]\n"
        "                     item to\n"
        "rhino request: error: argument --find: a hint's probability must be in (0, 1], got 1.5\n",
    ),
    (
        "bus frob",
        "usage: rhino bus [-h] VERB ...\n"
        "rhino bus: error: argument VERB: invalid choice: 'frob' "
        "(choose from 'list', 'echo', 'hz', 'call')\n",
    ),
    ("status --bogus", "usage: rhino [-h] COMMAND ...\nrhino: error: unrecognized arguments: --bogus\n"),
    (
        "mail send",
        "usage: rhino mail send [-h] --from SENDER [--subject SUBJECT] [--to TO]\n"
        "                       [--in-reply-to IN_REPLY_TO]\n"
        "                       body\n"
        "rhino mail send: error: the following arguments are required: --from, body\n",
    ),
]


@pytest.mark.parametrize(("argv", "message"), BAD, ids=[a or "(none)" for a, _m in BAD])
def test_bad_arguments_exit_2_with_argparses_message(
    argv: str, message: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _exit(shlex.split(argv), capsys) == (2, "", message)


DOOR = json.dumps({"room": "A-120", "state": "close"})
REQUEST = {"item": "red-letter", "to": "michael-desk", "at": "meeting-table"}

# what each handler calls with what (the if-chain's calls): argv, "module.function", its arguments
CALLS: list[tuple[str, str, tuple[Any, ...]]] = [
    (
        f"up --speed 5 --scenario {SCENARIO} --seed 7 --inproc",
        "launch.up",
        (5.0, SCENARIO, 7, True, 20.0, None, False),
    ),
    ("up --timeout 3", "launch.up", (None, None, None, False, 3.0, None, False)),
    ("up --map museum", "launch.up", (None, None, None, False, 20.0, "museum", False)),
    ("up --secure", "launch.up", (None, None, None, False, 20.0, None, True)),
    ("down", "launch.down", ()),
    ("status --json", "launch.status", (True,)),
    ("kill colli --signal STOP", "launch.kill", ("colli", "STOP")),
    (
        "chaos --rate 3 --modules a,b --signal mixed --duration 60 --count 2 --seed 1 --json",
        "chaos.chaos_main",
        (3.0, "a,b", "mixed", 60.0, 2, 1, True),
    ),
    ("chaos --rate 3", "chaos.chaos_main", (3.0, None, "KILL", None, None, None, False)),
    ("world door A-120 close", "bus_tools.call", ("rhino/world/srv/door", DOOR, 3.0)),
    ("drive A-117 parking", "drive.drive", (["A-117", "parking"],)),
    (
        f"run {SCENARIO} --speed 20 --json --seed 3 --inproc",
        "run.run",
        (SCENARIO, 20.0, True, 3, True, {}, False),
    ),
    (f"run {SCENARIO}", "run.run", (SCENARIO, None, False, None, False, {}, False)),
    (f"run {SCENARIO} --secure", "run.run", (SCENARIO, None, False, None, False, {}, True)),
    (
        "request red-letter michael-desk --at meeting-table",
        "bus_tools.call",
        ("rhino/src_agent/srv/request", json.dumps(REQUEST), 5.0),
    ),
    (
        "request red-letter michael-desk --at meeting-table --before 12:30",
        "bus_tools.call",
        ("rhino/src_agent/srv/request", json.dumps(REQUEST | {"before": "12:30"}), 5.0),
    ),
    ("trace", "src_views.show", ("trace", False)),
    ("fluents --json", "src_views.show", ("fluents", True)),
    ("plan", "src_views.show", ("plan", False)),
    ("tasks --json", "src_views.show", ("tasks", True)),
    ("console --duration 3", "console.app.run", (3.0, None)),
    ("console", "console.app.run", (None, None)),
    ("console --replay run.mcap", "console.app.run", (None, "run.mcap")),
    ("bus list --duration 2", "bus_tools.list_keys", (2.0,)),
    ("bus echo K --count 3 --timeout 1", "bus_tools.echo", ("K", 3, 1.0)),
    ("bus hz K", "bus_tools.hz", ("K", 2.0)),
    ("bus call K", "bus_tools.call", ("K", "{}", 3.0)),
    ("bus call K '{\"a\": 1}' --timeout 1", "bus_tools.call", ("K", '{"a": 1}', 1.0)),
    ("mail inbox wolfram --json", "mail_cmd.inbox", ("wolfram", True)),
    ("mail refused --json", "mail_cmd.refused", ("rhino", True)),
]


@pytest.mark.parametrize(("argv", "target", "expected"), CALLS, ids=[c[0][:50] for c in CALLS])
def test_main_runs_the_handler_which_calls_the_command(
    argv: str, target: str, expected: tuple[Any, ...], monkeypatch: pytest.MonkeyPatch
) -> None:
    calls: list[tuple[Any, ...]] = []

    def fake(*args: Any) -> int:
        calls.append(args)
        return 7

    monkeypatch.setattr(f"rhino_cli.{target}", fake)
    assert main(shlex.split(argv)) == 7
    assert calls == [expected]


def test_help_imports_no_zenoh_rich_world_or_src() -> None:
    res = subprocess.run(
        [sys.executable, "-X", "importtime", "-m", "rhino_cli.main", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 0 and res.stdout.startswith("usage: rhino [-h] COMMAND ..."), res.stderr
    imported = set(re.findall(r"^import time:.*\| *([\w.]+)$", res.stderr, re.M))
    assert "rhino_cli.launch_cmd" in imported  # the log is there: the command modules were imported
    heavy = {"zenoh", "rich", "world", "src_agent", "tcx", "modules", "maps", "msgpack", "numpy", "yaml"}
    assert not {name for name in imported if name.split(".")[0] in heavy}
    implementations = {"launch", "chaos", "run", "drive", "console", "bus_tools", "src_views", "client"}
    assert not imported & {f"rhino_cli.{name}" for name in implementations}
