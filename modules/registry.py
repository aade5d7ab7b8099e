"""The programs of a Rhino system, in one list that the launch, the HLI, chaos and the CLI read.

`deploy/supervisord.conf` starts these programs; this list says what each one is:

* **module**: a functional module or the SRC — liveliness token, heartbeat, watched and
  restarted by the HLI, a victim for `rhino chaos`;
* **watchdog**: the HLI itself — restarted by supervisord (nobody else watches the watcher);
* **environment**: what the robot lives in, not part of it — the emulated hardware and office
  (world) and the building's mail server (mail_stub): never restarted by the HLI, never
  killed by chaos;
* **infrastructure**: supervisord programs that are not modules (no liveliness token) — the
  zenoh router (restarted by supervisord) and the in-process host of `rhino up --inproc`.

`host` is where a program runs in a deployment on two computers (book §2.3.1: Rhino's on-board
computers and off-board workstations): the **robot** host has the hardware and what must run
next to it (the world standing in for the hardware, the hardware servers, localization, door
estimator, planner, colli, active localization, Recipe, the router and its HLI); the **station**
has the map server, the SRC, the mail and language servers and the mail stub. On one computer
it is the role a module's bus session takes under `rhino up --secure` (docs/security.md).

`entry` names the class a module runs ("package.module:Class"): the in-process host
(`python -m tcx.host modules.registry`) starts the modules that have one in one process.
`critical` modules are those the world holds sim time for when they lag (its `critical`
parameter defaults to the same list; a unit test keeps the two equal).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

MODULE, WATCHDOG, ENVIRONMENT, INFRASTRUCTURE = "module", "watchdog", "environment", "infrastructure"
ROBOT, STATION = "robot", "station"


@dataclass(frozen=True)
class Program:
    name: str
    role: str
    entry: str | None = None  # "package.module:Class" (hosted by `--inproc`); None: its own process only
    critical: bool = False
    switch: str | None = None  # the environment variable that starts it ("true"); None: always started
    host: str = ROBOT  # ROBOT | STATION


PROGRAMS: tuple[Program, ...] = (
    Program("router", INFRASTRUCTURE),
    Program("inproc", INFRASTRUCTURE),
    Program("world", ENVIRONMENT),
    Program("hli", WATCHDOG),
    Program("map_server", MODULE, "modules.map_server.node:MapServer", host=STATION),
    Program("base_server", MODULE, "modules.base_server.node:BaseServer"),
    Program("laser_server", MODULE, "modules.laser_server.node:LaserServer"),
    Program("sonar_server", MODULE, "modules.sonar_server.node:SonarServer"),
    Program("camera_server", MODULE, "modules.camera_server.node:CameraServer"),
    Program("pantilt_server", MODULE, "modules.pantilt_server.node:PanTiltServer"),
    Program("buttons_server", MODULE, "modules.buttons_server.node:ButtonsServer"),
    Program("speech_server", MODULE, "modules.speech_server.node:SpeechServer"),
    Program("mail_stub", ENVIRONMENT, "modules.mail_stub.node:MailStub", host=STATION),
    Program("email_server", MODULE, "modules.email_server.node:EmailServer", host=STATION),
    Program("nl_server", MODULE, "modules.nl_server.node:NlServer", host=STATION),
    Program("localization", MODULE, "modules.localization.node:Localization", critical=True),
    Program("door_estimator", MODULE, "modules.door_estimator.node:DoorEstimatorNode", critical=True),
    Program("planner", MODULE, "modules.planner.node:PlannerNode"),
    Program("colli", MODULE, "modules.colli.node:Colli", critical=True),
    Program("active_localization", MODULE, "modules.active_localization.node:ActiveLocalization"),
    Program("recipe", MODULE, "modules.recipe.capture.node:CaptureServer"),
    Program("src_agent", MODULE, "src_agent.node:SrcAgent", critical=True, host=STATION),
    # `--record` only, in a process of its own
    Program("recorder", MODULE, switch="RHINO_RECORD", host=STATION),
)
BY_NAME: dict[str, Program] = {p.name: p for p in PROGRAMS}

# What the in-process host starts, in this order (the same classes the per-module processes run).
HOSTED: dict[str, str] = {p.name: p.entry for p in PROGRAMS if p.entry is not None}
MODULES: tuple[str, ...] = tuple(p.name for p in PROGRAMS if p.role == MODULE)  # watched by the HLI
INFRA: tuple[str, ...] = tuple(p.name for p in PROGRAMS if p.role == INFRASTRUCTURE)  # no liveliness token
NEVER_KILLED: tuple[str, ...] = tuple(p.name for p in PROGRAMS if p.role in (ENVIRONMENT, INFRASTRUCTURE))
CRITICAL: tuple[str, ...] = tuple(p.name for p in PROGRAMS if p.critical)
HOST_OF: dict[str, str] = {p.name: p.host for p in PROGRAMS}


def role(name: str) -> str:
    """The role of a program; a name not in the list (a Recipe processing server, a test's
    module) is a module."""
    program = BY_NAME.get(name)
    return program.role if program is not None else MODULE


def started(name: str, env: Mapping[str, str]) -> bool:
    """Whether supervisord starts program `name` in a system launched with `env` (the recorder
    only with `--record`): the HLI watches, and chaos kills, only what runs."""
    program = BY_NAME.get(name)
    return program is None or program.switch is None or env.get(program.switch) == "true"
