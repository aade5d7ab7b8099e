"""Every topic of the bus, declared once: its key, its schema, whether it is latched.

A `Topic` pairs a key expression with the message type that travels on it, so a publisher and
its subscribers cannot disagree: `bus.send(POSE, estimate)` refuses anything but a
`PoseEstimate`, `bus.on(POSE, handler)` decodes and validates as a `PoseEstimate` (a message
that fails is counted and logged with its key, never raised into the handler), and a latched
topic is published with history so that late joiners get the last value by query. Families of
keys (one per door, per module) are declared with a `*` and made concrete with `of`.

Services and actions are named in `tcx/keys.py`; their requests are `Call`s and their replies
`Reply`s (or the action messages).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Generic, TypeVar

from tcx import keys
from tcx.messages import (
    Battery,
    Bumpers,
    ButtonLight,
    ButtonPress,
    Clock,
    DoorState,
    Email,
    LaserScan,
    MailDelivered,
    MailSent,
    MapDescription,
    ModuleConfig,
    ModuleStates,
    Odometry,
    PanTilt,
    PlanText,
    PoseEstimate,
    Progress,
    Replan,
    SonarScan,
    SrcEvent,
    SrcRequests,
    Status,
    Truth,
    Utterance,
    Velocity,
    VisualEvent,
    WorldEvent,
)
from tcx.schema import Message

M = TypeVar("M", bound=Message)


@dataclass(frozen=True)
class Topic(Generic[M]):
    key: str
    schema: type[M]
    latched: bool = False
    doc: str = ""

    def of(self, *parts: str) -> Topic[M]:
        """The concrete topic of a family (`DOOR.of("A-120")`, `STATUS.of("colli")`)."""
        key = self.key
        for part in parts:
            if "*" not in key:
                raise ValueError(f"{self.key}: no wildcard left for {part!r}")
            key = key.replace("*", part, 1)
        return Topic(key, self.schema, self.latched, self.doc)

    def name_of(self, key: str) -> str:
        """The part of a concrete `key` that the family's first wildcard stands for."""
        head, _, tail = self.key.partition("*")
        if not (key.startswith(head) and key.endswith(tail)):
            raise ValueError(f"{key} is not a key of {self.key}")
        return key[len(head) : len(key) - len(tail)]


# ---------------------------------------------------------------- infrastructure
CLOCK = Topic(keys.CLOCK, Clock, doc="sim time, published by the world")
STATUS = Topic("rhino/*/status", Status, doc="each module's heartbeat, once a wall second")
PROGRESS = Topic("rhino/*/progress", Progress, doc="how far a critical module has processed (backpressure)")
CONFIG = Topic("rhino/*/config", ModuleConfig, latched=True, doc="what others configured in a module")
MODULES = Topic(keys.data("hli", "modules"), ModuleStates, latched=True, doc="the HLI's view of every module")

# ---------------------------------------------------------------- the world's side of the hardware
HW_BASE_CMD = Topic(keys.HW_BASE_CMD, Velocity)
HW_ODOMETRY = Topic(keys.HW_ODOMETRY, Odometry)
HW_BUMPERS = Topic(keys.HW_BUMPERS, Bumpers)
HW_BATTERY = Topic(keys.HW_BATTERY, Battery)
HW_LASER = Topic(keys.HW_LASER + "/*", LaserScan, doc="front and rear half scans")
HW_SONAR = Topic(keys.HW_SONAR, SonarScan)
HW_PANTILT_CMD = Topic(keys.HW_PANTILT_CMD, PanTilt)
HW_PANTILT_STATE = Topic(keys.HW_PANTILT_STATE, PanTilt)
HW_BUTTON_LIGHT = Topic(keys.HW_BUTTON_LIGHT, ButtonLight)
HW_BUTTON_PRESS = Topic(keys.HW_BUTTON_PRESS, ButtonPress)
HW_SPEECH = Topic(keys.HW_SPEECH, Utterance)
WORLD_TRUTH = Topic(keys.WORLD_TRUTH, Truth, doc="ground truth: tests, reports, the recorder only")
WORLD_EVENTS = Topic(keys.WORLD_EVENTS, WorldEvent)

# ---------------------------------------------------------------- hardware servers
CMD_VEL = Topic(keys.data("base_server", "cmd_vel"), Velocity)
ODOMETRY = Topic(keys.data("base_server", "odometry"), Odometry)
BUMPERS = Topic(keys.data("base_server", "bumpers"), Bumpers)
BATTERY = Topic(keys.data("base_server", "battery"), Battery, latched=True)
SCAN = Topic(keys.data("laser_server", "scan"), LaserScan, doc="the full 360° scan")
SONAR = Topic(keys.data("sonar_server", "scan"), SonarScan)
PANTILT = Topic(keys.data("pantilt_server", "state"), PanTilt, latched=True)
PRESS = Topic(keys.data("buttons_server", "press"), ButtonPress)
UTTERANCE = Topic(keys.data("speech_server", "utterance"), Utterance)

# ---------------------------------------------------------------- perception and navigation
MAP = Topic(keys.data("map_server", "map"), MapDescription, latched=True)
POSE = Topic(keys.data("localization", "pose"), PoseEstimate, latched=True)
DOOR = Topic(keys.data("door_estimator", "door/*"), DoorState, latched=True, doc="one belief a door")
REPLAN = Topic(keys.data("planner", "replan"), Replan)
VISUAL_EVENT = Topic(keys.data("recipe", "event"), VisualEvent)

# ---------------------------------------------------------------- mail
MAIL_DELIVERED = Topic(
    keys.data("mail_stub", "delivered"), MailDelivered, doc="a hint: the Maildir is the truth"
)
MAIL = Topic(keys.data("email_server", "mail"), Email, doc="each new mail, until acknowledged")
LAST_MAIL = Topic(keys.data("email_server", "last"), Email, latched=True)
MAIL_SENT = Topic(keys.data("email_server", "sent"), MailSent)

# ---------------------------------------------------------------- the SRC
SRC_TRACE = Topic(keys.data("src_agent", "trace"), SrcEvent, doc="every event of the SRC's trace")
SRC_REQUESTS = Topic(keys.data("src_agent", "requests"), SrcRequests, latched=True)
SRC_PLAN = Topic(keys.data("src_agent", "plan"), PlanText, latched=True, doc="the running plan as RPL text")

ALL: tuple[Topic[Message], ...] = tuple(v for v in list(globals().values()) if isinstance(v, Topic))
