"""Every message type that travels on the bus (one schema each, with a version).

Sensor arrays travel as little-endian float32 bytes (`ranges`), images as raw bytes: msgpack
carries them without a copy per element. Use `floats()`/`pack_floats()` to convert.
"""

from __future__ import annotations

from dataclasses import field
from typing import Any

import numpy as np

from tcx.schema import Message, message


def pack_floats(values: Any) -> bytes:
    return np.asarray(values, dtype="<f4").tobytes()


def floats(data: bytes) -> np.ndarray:
    if len(data) % 4:
        raise ValueError("float32 array length is not a multiple of 4")
    return np.frombuffer(data, dtype="<f4")


# ---------------------------------------------------------------- infrastructure
@message("clock")
class Clock(Message):
    t: float  # sim seconds since the world started
    speed: float  # requested ceiling, sim s per wall s
    achieved: float  # measured over the last seconds
    wall: float  # sender's wall clock (epoch s) at `t`
    paused: bool = False


@message("status")
class Status(Message):
    name: str
    seq: int
    state: str  # starting | running | degraded | stopping
    pid: int
    lag: float  # how late the main loop ran its last heartbeat timer (wall s)
    uptime: float
    malformed: int = 0
    info: dict[str, Any] | None = None


@message("progress")
class Progress(Message):
    """How far (in sim time) a module has processed its inputs: the world's backpressure signal."""

    name: str
    t: float


@message("call")
class Call(Message):
    """Generic request of a service: named arguments (what `rhino bus call KEY JSON` sends)."""

    args: dict[str, Any]


@message("reply")
class Reply(Message):
    ok: bool
    error: str = ""
    data: Any = None


# ---------------------------------------------------------------- actions
@message("action-goal")
class ActionGoal(Message):
    goal_id: str
    args: dict[str, Any]


@message("action-feedback")
class ActionFeedback(Message):
    goal_id: str
    data: dict[str, Any]


@message("action-result")
class ActionResult(Message):
    goal_id: str
    status: str  # succeeded | failed | cancelled
    reason: str = ""
    data: dict[str, Any] | None = None


@message("action-cancel")
class ActionCancel(Message):
    goal_id: str


# ---------------------------------------------------------------- base
@message("velocity")
class Velocity(Message):
    v: float  # m/s
    w: float  # rad/s


@message("odometry")
class Odometry(Message):
    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float


@message("bumpers")
class Bumpers(Message):
    t: float
    contacts: list[bool]


@message("battery")
class Battery(Message):
    t: float
    level: float  # 0..1
    charging: bool


# ---------------------------------------------------------------- range sensors
@message("laser-scan")
class LaserScan(Message):
    t: float
    angle_min: float
    increment: float
    range_max: float
    ranges: bytes  # float32
    odom: list[float]  # odometry pose [x, y, theta] at the time of the scan


@message("sonar-scan")
class SonarScan(Message):
    t: float
    angle_min: float
    increment: float
    range_max: float
    ranges: bytes  # float32
    odom: list[float]


# ---------------------------------------------------------------- camera
@message("image")
class Image(Message):
    id: int
    t: float
    width: int
    height: int
    channels: int  # 3 = BGR, 1 = grey
    data: bytes
    pan: float
    tilt: float


@message("pantilt")
class PanTilt(Message):
    pan: float
    tilt: float


# ---------------------------------------------------------------- buttons and speech
@message("button-light")
class ButtonLight(Message):
    colour: str
    mode: str  # off | on | blink


@message("button-press")
class ButtonPress(Message):
    t: float
    colour: str


@message("utterance")
class Utterance(Message):
    t: float
    text: str
    act: dict[str, Any] | None = None  # structured content people in the world act on


# ---------------------------------------------------------------- world
@message("world-event")
class WorldEvent(Message):
    t: float
    kind: str
    data: dict[str, Any]


@message("truth")
class Truth(Message):
    """Ground truth: for the recorder, tests and reports only — never for the controller."""

    t: float
    data: dict[str, Any]


# ---------------------------------------------------------------- mail (mail_stub, email_server)
@message("mail-delivered")
class MailDelivered(Message):
    """The SMTP stub stored a message in a Maildir (a hint: the Maildir is the truth)."""

    to: str  # the recipient's person name (the Maildir's folder)
    id: str  # the message's Maildir unique name


@message("email")
class Email(Message):
    """A mail to the robot, decoded to plain text (LAST-EMAIL / NEW-EMAIL?, book §3.1.2)."""

    id: str  # Maildir unique name: stable until acknowledged and after
    sender: str  # address of the From header (or the envelope sender)
    to: str
    date: str  # the Date header as written (RFC 2822), or the delivery time
    subject: str
    body: str  # plain text: text/plain part, or text from HTML; attachments left out
    timestamp: float | None = None  # epoch seconds of `date`, None when it has none
    sender_name: str = ""
    message_id: str = ""
    in_reply_to: str = ""
    notes: list[str] = field(default_factory=list)  # what the decoder had to repair or leave out
    t: float = 0.0  # sim time at which the email server announced it


@message("mail-sent")
class MailSent(Message):
    """The robot sent a mail (EXECUTE-SPEECH-ACT on the :EMAIL channel)."""

    t: float
    to: str
    subject: str
    body: str
    message_id: str
    in_reply_to: str = ""


# --------------------------------------------------------- navigation (localization, door estimator, planner)
@message("pose-estimate")
class PoseEstimate(Message):
    """Localization's belief: the book's ROBOT-X/Y/O, POS-ACCURACY and POS-AMBIGUITY."""

    t: float
    x: float
    y: float
    theta: float
    cov: list[float]  # 3x3 row-major covariance of (x, y, theta)
    accuracy: float  # diameter of the global maximum (m)
    ambiguity: int  # number of local maxima above threshold
    n_particles: int
    hypotheses: list[list[float]]  # [x, y, theta, weight] per local maximum, best first
    localized: bool


@message("door-state")
class DoorState(Message):
    """The door estimator's belief about one door (angle in radians, 0 closed)."""

    t: float
    door: str
    angle: float
    state: str  # open | closed | ajar
    confidence: float
    changed: bool


@message("replan")
class Replan(Message):
    """The planner's beliefs changed (a door): plans obtained before are out of date."""

    t: float
    reason: str
    doors: dict[str, float]


# ---------------------------------------------------------------- image processing (recipe)
@message("visual-event")
class VisualEvent(Message):
    """A visual event designator (§3.1.4): its local id, event class, where in which image, when."""

    id: str  # local identifier of the watcher's event, e.g. "watch-1/7"
    kind: str  # the event class, e.g. image-region-with-motion
    bbox: list[int]  # x, y, w, h in image pixels
    t: float
    image: int  # Recipe image index
    watch: int  # the watch that saw it
    data: dict[str, Any] | None = None


# ---------------------------------------------------------------- the SRC
@message("src-event")
class SrcEvent(Message):
    """One entry of the SRC's event trace (kinds of SCENARIOS.md: request-received, ...)."""

    t: float  # sim time
    wall: float  # wall clock (epoch s): reaction times are measured on it
    kind: str
    data: dict[str, Any]


@message("src-request")
class RequestView(Message):
    """A request as the SRC reports it (the JSON of `rhino run` says `from` for `sender`)."""

    id: str
    item: str
    to: str
    status: str  # pending | delivered | failed | rejected | cancelled
    source: str = "request"
    at: str | None = None
    sender: str | None = None
    text: str | None = None
    deadline: float | None = None
    reason: str | None = None
    picked_up_at: float | None = None
    delivered_at: float | None = None


@message("src-requests")
class SrcRequests(Message):
    """The SRC's requests and whether it is idle (every request ended, the robot parked), and its
    beliefs about the doors it has seen: room -> {state (believed, None once forgotten), p_open}."""

    requests: list[RequestView]
    idle: bool
    doors: dict[str, dict[str, Any]] | None = None


@message("plan-text")
class PlanText(Message):
    """The running plan as RPL text (`rhino plan`)."""

    text: str


# ---------------------------------------------------------------- the map, module states and configurations
@message("map-description")
class MapDescription(Message):
    """The SATD map as the map server describes it to clients that draw or reason about it."""

    name: str
    bounds: list[float]  # x0, y0, x1, y1 (m)
    walls: list[list[float]]  # x0, y0, x1, y1 each
    regions: list[dict[str, Any]]  # {name, kind, rect}
    doors: list[dict[str, Any]]  # {name, hinge, width, side, p_open}
    objects: list[dict[str, Any]]  # furniture and places: {name, category, room, ...}


@message("module-state")
class ModuleState(Message):
    """One module as the HLI sees it."""

    state: str  # unknown | up | down | hung | restarting | failed
    alive: bool
    restarts: int
    down_seconds: float
    reason: str = ""
    last_restart_latency: float | None = None  # wall s from down to alive again


@message("module-states")
class ModuleStates(Message):
    """The HLI's table of every module it watches (latched on rhino/hli/modules)."""

    modules: dict[str, ModuleState]


@message("module-config")
class ModuleConfig(Message):
    """What other modules configured in `module` (registrations, travel mode, last pose): the
    HLI keeps it and hands it back to the module's `srv/restore` after a restart."""

    module: str
    config: dict[str, Any]
    pid: int = 0  # the publishing process: the HLI believes only the module's own (modules/hli/sources.py)
