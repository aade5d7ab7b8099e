"""Rhino's bus messages as Foxglove schema messages: what `rhino foxglove` logs on its channels.

Plain functions (and two small accumulators) of the decoded messages of `tcx/messages.py`, no
bus, so that a unit test calls them directly. Frames: `map` is the SATD map's frame (metres,
x east, y north, z up), `base_link` the robot's (x ahead); the laser scan is in `base_link`, and
the pose estimate places `base_link` in `map`. Every message is stamped with the sim time of the
bus message it came from, so scans, poses and transforms line up in the 3D panel even when the
sim runs faster than the wall clock (and a replay shows its own times).

It imports the Foxglove SDK, the optional extra: only `rhino_cli.foxglove_server` imports this
module, after `rhino foxglove` has checked that the extra is installed.
"""

from __future__ import annotations

import json
import math
from collections import deque
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import numpy as np
from foxglove.messages import (
    Color,
    CubePrimitive,
    FrameTransform,
    Grid,
    LinePrimitive,
    LinePrimitiveLineType,
    Log,
    LogLevel,
    PackedElementField,
    PackedElementFieldNumericType,
    Point3,
    Pose,
    PoseInFrame,
    Quaternion,
    SceneEntity,
    SceneUpdate,
    TextPrimitive,
    Timestamp,
    Vector2,
    Vector3,
)
from foxglove.messages import LaserScan as FoxgloveScan

from maps.satd import Door, Region
from tcx.messages import (
    DoorState,
    LaserScan,
    MapDescription,
    Odometry,
    PoseEstimate,
    SrcEvent,
    SrcRequests,
    Truth,
    floats,
)

MAP_FRAME = "map"
ROBOT_FRAME = "base_link"
RESOLUTION = 0.05  # m per grid cell: a 20 cm wall is four cells
PATH_STEP = 0.05  # m the robot moves before the path gets another point
PATH_POINTS = 20_000  # the newest points kept: a kilometre of path at PATH_STEP
PATH_JUMP = 1.0  # m between two estimates that is no drive but a relocalization

# RGBA bytes of the map grid: a floor plan, dark walls on light floors, nothing outside the rooms
WALL = (60, 60, 60, 255)
FLOOR = (235, 235, 235, 255)
DOOR_COLOURS = {
    "open": (0.2, 0.75, 0.2, 1.0),
    "ajar": (1.0, 0.6, 0.1, 1.0),
    "closed": (0.85, 0.15, 0.15, 1.0),
}
UNKNOWN = (0.6, 0.6, 0.6, 1.0)
ITEM_COLOURS = {
    "red": (0.85, 0.1, 0.1, 1.0),
    "green": (0.1, 0.7, 0.2, 1.0),
    "blue": (0.15, 0.3, 0.9, 1.0),
    "yellow": (0.95, 0.85, 0.1, 1.0),
    "white": (0.95, 0.95, 0.95, 1.0),
    "black": (0.1, 0.1, 0.1, 1.0),
}
ITEM_SIZE = 0.2  # m: an item's cube, and how high items on one piece of furniture are stacked
TABLE_TOP = 0.75  # m: items lie on the furniture, or ride on the robot at this height
SRC_WARNINGS = frozenset({"failure", "collision", "plan-library-damaged"})  # trace kinds logged as warnings
EPS = 1e-6  # absorbs float error at cell edges: a wall ending on a cell edge does not spill over


# ---------------------------------------------------------------- time and geometry
def nanos(t: float) -> int:
    """Sim seconds as the log time of a channel message (ns, rounded: 1.2 s is not 1.199999999)."""
    return round(max(t, 0.0) * 1e9)


def stamp(t: float) -> Timestamp:
    """Sim seconds as a Foxglove timestamp (the sim's epoch is its start), to the nanosecond of `nanos`."""
    sec, nsec = divmod(nanos(t), 1_000_000_000)
    return Timestamp(sec, nsec)


def _yaw(theta: float) -> Quaternion:
    return Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2), w=math.cos(theta / 2))


def _pose(x: float, y: float, z: float = 0.0, theta: float = 0.0) -> Pose:
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=_yaw(theta))


def _colour(rgba: Sequence[float]) -> Color:
    r, g, b, a = rgba
    return Color(r=r, g=g, b=b, a=a)


def _label(text: str, x: float, y: float, z: float) -> TextPrimitive:
    return TextPrimitive(
        pose=_pose(x, y, z),
        billboard=True,
        font_size=14.0,
        scale_invariant=True,
        color=_colour((1.0, 1.0, 1.0, 1.0)),
        text=text,
    )


# ---------------------------------------------------------------- the map
def _raster(rects: Iterable[Sequence[float]], bounds: Sequence[float], resolution: float) -> np.ndarray:
    """Cells (rows = y, cols = x) covered by axis-aligned rectangles [x0, y0, x1, y1]."""
    bx0, by0, bx1, by1 = bounds
    ny, nx = math.ceil((by1 - by0) / resolution - EPS), math.ceil((bx1 - bx0) / resolution - EPS)
    grid = np.zeros((ny, nx), dtype=bool)
    for x0, y0, x1, y1 in rects:
        c0, c1 = math.floor((x0 - bx0) / resolution + EPS), math.ceil((x1 - bx0) / resolution - EPS)
        r0, r1 = math.floor((y0 - by0) / resolution + EPS), math.ceil((y1 - by0) / resolution - EPS)
        grid[max(r0, 0) : max(r1, 0), max(c0, 0) : max(c1, 0)] = True
    return grid


def occupancy(desc: MapDescription, resolution: float = RESOLUTION) -> np.ndarray:
    """The map's walls as a boolean grid (rows = y from the map's lower bound, cols = x)."""
    return _raster(desc.walls, desc.bounds, resolution)


def map_grid(desc: MapDescription, t: float, resolution: float = RESOLUTION) -> Grid:
    """The map as an RGBA grid in `map`: the 3D panel draws it as a floor plan without settings."""
    walls = occupancy(desc, resolution)
    rgba = np.zeros((*walls.shape, 4), dtype=np.uint8)
    rgba[_raster((r["rect"] for r in desc.regions), desc.bounds, resolution)] = FLOOR
    rgba[walls] = WALL
    ny, nx, _ = rgba.shape
    return Grid(
        timestamp=stamp(t),
        frame_id=MAP_FRAME,
        pose=_pose(desc.bounds[0], desc.bounds[1]),
        column_count=nx,
        cell_size=Vector2(x=resolution, y=resolution),
        row_stride=nx * 4,
        cell_stride=4,
        fields=[
            PackedElementField(name=name, offset=i, type=PackedElementFieldNumericType.Uint8)
            for i, name in enumerate(("red", "green", "blue", "alpha"))
        ],
        data=rgba.tobytes(),
    )


def map_doors(desc: MapDescription) -> dict[str, Door]:
    """The map's doors as the SATD map's own `Door`s, so that a leaf is drawn where the world swings it."""
    rects = {r["name"]: r["rect"] for r in desc.regions}
    doors = {}
    for d in desc.doors:
        hx, hy = d["hinge"]
        x0, y0, x1, y1 = rects.get(f"doorway-{d['name']}", (hx, hy, hx, hy))
        doorway = Region(f"doorway-{d['name']}", "doorway", x0, y0, x1, y1)
        doors[d["name"]] = Door(d["name"], d["name"], d["side"], (hx, hy), d["width"], d["p_open"], doorway)
    return doors


def places(desc: MapDescription) -> dict[str, tuple[float, float]]:
    """Where each piece of furniture and each place of the map stands (x, y)."""
    return {o["name"]: (o["pose"][0], o["pose"][1]) for o in desc.objects if "pose" in o}


# ---------------------------------------------------------------- the robot
def laser_scan(msg: LaserScan) -> FoxgloveScan:
    """The full 360° scan in `base_link`; a beam at the laser's maximum range saw nothing (+inf,
    as REP 117 has it), so the panel draws no ring of phantom points at 8 m."""
    beams = floats(msg.ranges)
    ranges = beams.astype(float)
    ranges[beams >= np.float32(msg.range_max)] = math.inf  # compared in float32, as the beams travel
    return FoxgloveScan(
        timestamp=stamp(msg.t),
        frame_id=ROBOT_FRAME,
        pose=_pose(0.0, 0.0),
        start_angle=msg.angle_min,
        end_angle=msg.angle_min + msg.increment * max(len(ranges) - 1, 0),
        ranges=ranges.tolist(),
    )


def robot_pose(msg: PoseEstimate) -> PoseInFrame:
    """The localization's estimate in `map`."""
    return PoseInFrame(timestamp=stamp(msg.t), frame_id=MAP_FRAME, pose=_pose(msg.x, msg.y, theta=msg.theta))


def robot_transform(msg: PoseEstimate) -> FrameTransform:
    """`map` → `base_link` from the estimate: what places the scan (and the items the robot carries)."""
    return FrameTransform(
        timestamp=stamp(msg.t),
        parent_frame_id=MAP_FRAME,
        child_frame_id=ROBOT_FRAME,
        translation=Vector3(x=msg.x, y=msg.y, z=0.0),
        rotation=_yaw(msg.theta),
    )


def odometry_pose(msg: Odometry) -> PoseInFrame:
    """Dead reckoning in `map` (odometry starts at the robot's start pose): beside the estimate it
    shows how far the wheels have drifted."""
    return PoseInFrame(timestamp=stamp(msg.t), frame_id=MAP_FRAME, pose=_pose(msg.x, msg.y, theta=msg.theta))


class Path:
    """The estimated path so far, a point each PATH_STEP metres (the newest PATH_POINTS of them).

    It breaks where the estimate jumps — while the robot is not localized, and by more than
    PATH_JUMP between two estimates (a relocalization, a kidnap) — so that the panel draws no
    line across walls to where the robot never drove.
    """

    def __init__(self) -> None:
        self.segments: deque[deque[tuple[float, float]]] = deque()
        self.size = 0
        self.t = 0.0
        self._broken = True

    def add(self, msg: PoseEstimate) -> bool:
        """Take a pose estimate; True when it changed the path."""
        if not msg.localized:
            self._broken = True
            return False
        here = (msg.x, msg.y)
        step = math.dist(self.segments[-1][-1], here) if self.segments else math.inf
        if step < PATH_STEP and not self._broken:
            return False
        if self._broken or step > PATH_JUMP:
            self.segments.append(deque())
        self._broken = False
        self.segments[-1].append(here)
        self.size += 1
        self.t = msg.t
        while self.size > PATH_POINTS:
            self.segments[0].popleft()
            self.size -= 1
            if not self.segments[0]:
                self.segments.popleft()
        return True

    def scene(self) -> SceneUpdate:
        lines = [
            LinePrimitive(
                type=LinePrimitiveLineType.LineStrip,
                pose=_pose(0.0, 0.0),
                thickness=0.04,
                points=[Point3(x=x, y=y, z=0.02) for x, y in segment],
                color=_colour((0.1, 0.5, 1.0, 1.0)),
            )
            for segment in self.segments
        ]
        entity = SceneEntity(timestamp=stamp(self.t), frame_id=MAP_FRAME, id="path", lines=lines)
        return SceneUpdate(entities=[entity])


# ---------------------------------------------------------------- doors and items
def door_scene(doors: Mapping[str, Door], states: Iterable[DoorState]) -> SceneUpdate:
    """The door estimator's beliefs: each door's leaf at its estimated angle, coloured by state,
    with its name, state and confidence. One entity a door, so a new belief replaces the old."""
    entities = []
    for st in states:
        door = doors.get(st.door)
        if door is None:
            continue
        (hx, hy), (ex, ey) = door.hinge, door.leaf_end(st.angle)
        leaf = LinePrimitive(
            type=LinePrimitiveLineType.LineStrip,
            pose=_pose(0.0, 0.0),
            thickness=0.08,
            points=[Point3(x=hx, y=hy, z=0.05), Point3(x=ex, y=ey, z=0.05)],
            color=_colour(DOOR_COLOURS.get(st.state, UNKNOWN)),
        )
        cx, cy = door.centre
        text = f"{st.door} {st.state} {st.confidence:.2f}"
        entities.append(
            SceneEntity(
                timestamp=stamp(st.t),
                frame_id=MAP_FRAME,
                id=f"door/{st.door}",
                lines=[leaf],
                texts=[_label(text, cx, cy, 0.6)],
            )
        )
    return SceneUpdate(entities=entities)


def item_colour(item: str) -> Color:
    """An item's colour from its name ("red-letter" is red), grey when the name has none."""
    word = next((w for w in item.split("-") if w in ITEM_COLOURS), None)
    return _colour(ITEM_COLOURS[word] if word else UNKNOWN)


def item_scene(desc: MapDescription, truth: Truth) -> SceneUpdate:
    """Where the items truly are (ground truth): a cube with its name on the furniture it lies on,
    stacked when several share one, or riding on the robot (in `base_link`, so it moves with it)."""
    where = places(desc)
    stacked: dict[str, int] = {}
    entities = []
    for item, at in sorted(truth.data.get("items", {}).items()):
        if at == "robot":
            frame, (x, y) = ROBOT_FRAME, (0.0, 0.0)
        elif at in where:
            frame, (x, y) = MAP_FRAME, where[at]
        else:
            continue
        level = stacked[at] = stacked.get(at, -1) + 1
        z = TABLE_TOP + ITEM_SIZE * (level + 0.5)
        cube = CubePrimitive(
            pose=_pose(x, y, z),
            size=Vector3(x=ITEM_SIZE, y=ITEM_SIZE, z=ITEM_SIZE * 0.6),
            color=item_colour(item),
        )
        entities.append(
            SceneEntity(
                timestamp=stamp(truth.t),
                frame_id=frame,
                id=f"item/{item}",
                cubes=[cube],
                texts=[_label(item, x, y, z + ITEM_SIZE)],
            )
        )
    return SceneUpdate(entities=entities)


# ---------------------------------------------------------------- the plan's events
def _detail(data: Mapping[str, Any]) -> str:
    """`key=value ...`, lists and maps as compact JSON."""
    scalar = (str, int, float, bool, type(None))
    return " ".join(
        f"{k}={v if isinstance(v, scalar) else json.dumps(v, default=str)}" for k, v in data.items()
    )


def event_log(msg: SrcEvent) -> Log:
    """One event of the SRC's trace as a log line: failures and collisions as warnings."""
    level = LogLevel.Warning if msg.kind in SRC_WARNINGS else LogLevel.Info
    text = f"{msg.kind} {_detail(msg.data)}".strip()
    return Log(timestamp=stamp(msg.t), level=level, message=text, name="src_agent")


class RequestLog:
    """Log lines for the SRC's requests: one when a request first appears and one each time its
    status changes (the latched request list repeats itself; the log should not)."""

    def __init__(self) -> None:
        self.status: dict[str, str] = {}

    def update(self, msg: SrcRequests, t: float) -> list[Log]:
        logs = []
        for r in msg.requests:
            if self.status.get(r.id) == r.status:
                continue
            self.status[r.id] = r.status
            level = LogLevel.Warning if r.status in ("failed", "rejected") else LogLevel.Info
            text = f"request {r.id} {r.item} → {r.to}: {r.status}" + (f" ({r.reason})" if r.reason else "")
            logs.append(Log(timestamp=stamp(t), level=level, message=text, name="requests"))
        return logs
