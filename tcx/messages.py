"""Every message type that travels on the bus (one schema each, with a version).

Sensor arrays travel as little-endian float32 bytes (`ranges`), images as raw bytes: msgpack
carries them without a copy per element. Use `floats()`/`pack_floats()` to convert.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from tcx.schema import message


def pack_floats(values: Any) -> bytes:
    return np.asarray(values, dtype="<f4").tobytes()


def floats(data: bytes) -> np.ndarray:
    if len(data) % 4:
        raise ValueError("float32 array length is not a multiple of 4")
    return np.frombuffer(data, dtype="<f4")


# ---------------------------------------------------------------- infrastructure
@message("clock")
class Clock:
    t: float  # sim seconds since the world started
    speed: float  # requested ceiling, sim s per wall s
    achieved: float  # measured over the last seconds
    wall: float  # sender's wall clock (epoch s) at `t`
    paused: bool = False


@message("status")
class Status:
    name: str
    seq: int
    state: str  # starting | running | degraded | stopping
    pid: int
    lag: float  # how late the main loop ran its last heartbeat timer (wall s)
    uptime: float
    malformed: int = 0
    info: dict[str, Any] | None = None


@message("progress")
class Progress:
    """How far (in sim time) a module has processed its inputs: the world's backpressure signal."""

    name: str
    t: float


@message("call")
class Call:
    """Generic request of a service: named arguments (what `rhino bus call KEY JSON` sends)."""

    args: dict[str, Any]


@message("reply")
class Reply:
    ok: bool
    error: str = ""
    data: Any = None


# ---------------------------------------------------------------- actions
@message("action-goal")
class ActionGoal:
    goal_id: str
    args: dict[str, Any]


@message("action-feedback")
class ActionFeedback:
    goal_id: str
    data: dict[str, Any]


@message("action-result")
class ActionResult:
    goal_id: str
    status: str  # succeeded | failed | cancelled
    reason: str = ""
    data: dict[str, Any] | None = None


@message("action-cancel")
class ActionCancel:
    goal_id: str


# ---------------------------------------------------------------- base
@message("velocity")
class Velocity:
    v: float  # m/s
    w: float  # rad/s


@message("odometry")
class Odometry:
    t: float
    x: float
    y: float
    theta: float
    v: float
    w: float


@message("bumpers")
class Bumpers:
    t: float
    contacts: list[bool]


@message("battery")
class Battery:
    t: float
    level: float  # 0..1
    charging: bool


# ---------------------------------------------------------------- range sensors
@message("laser-scan")
class LaserScan:
    t: float
    angle_min: float
    increment: float
    range_max: float
    ranges: bytes  # float32
    odom: list[float]  # odometry pose [x, y, theta] at the time of the scan


@message("sonar-scan")
class SonarScan:
    t: float
    angle_min: float
    increment: float
    range_max: float
    ranges: bytes  # float32
    odom: list[float]


# ---------------------------------------------------------------- camera
@message("image")
class Image:
    id: int
    t: float
    width: int
    height: int
    channels: int  # 3 = BGR, 1 = grey
    data: bytes
    pan: float
    tilt: float


@message("pantilt")
class PanTilt:
    pan: float
    tilt: float


# ---------------------------------------------------------------- buttons and speech
@message("button-light")
class ButtonLight:
    colour: str
    mode: str  # off | on | blink


@message("button-press")
class ButtonPress:
    t: float
    colour: str


@message("utterance")
class Utterance:
    t: float
    text: str
    act: dict[str, Any] | None = None  # structured content people in the world act on


# ---------------------------------------------------------------- world
@message("world-event")
class WorldEvent:
    t: float
    kind: str
    data: dict[str, Any]


@message("truth")
class Truth:
    """Ground truth: for the recorder, tests and reports only — never for the controller."""

    t: float
    data: dict[str, Any]
