"""Geometry the world derives from the SATD map: what the robot's body hits, where people sit.

Kept free of pymunk so that the scenario loader can check start poses with the same notion
of "obstacle" the physics uses.
"""

from __future__ import annotations

import math

from maps import b21
from maps.satd import Box, SatdMap

ROBOT_BODY_HEIGHT = 1.0  # the B21's body hits every box that starts below this height
PERSON_RADIUS = 0.2  # a person's footprint for physics, lasers (legs) and sonars (torso)
VISITOR_RADIUS = 0.25  # a museum visitor's body (world/visitors.py): physics, lasers and sonars


def body_boxes(satd: SatdMap) -> list[Box]:
    """Static boxes the robot's body collides with: walls, table tops, legs, shelves, wastebaskets."""
    return [b for b in satd.boxes() if b.z0 < ROBOT_BODY_HEIGHT]


def obstacle_kind(box: Box) -> str:
    """The collision kind reported for a box: wall or furniture."""
    return "wall" if box.kind == "wall" else "furniture"


def _circle_hits_box(x: float, y: float, r: float, b: Box) -> bool:
    dx = max(b.x0 - x, 0.0, x - b.x1)
    dy = max(b.y0 - y, 0.0, y - b.y1)
    return dx * dx + dy * dy < r * r


def obstacle_at(satd: SatdMap, x: float, y: float, r: float) -> str | None:
    """The owner of the first body box a circle (x, y, r) overlaps, or None when it is free."""
    bx0, by0, bx1, by1 = satd.bounds
    if not (bx0 + r <= x <= bx1 - r and by0 + r <= y <= by1 - r):
        return "the outside of the map"
    for b in body_boxes(satd):
        if _circle_hits_box(x, y, r, b):
            return b.owner
    return None


def distance_to_furniture(satd: SatdMap, name: str, x: float, y: float) -> float:
    """Distance from a point to the footprint of a piece of furniture (0 inside it)."""
    x0, y0, x1, y1 = satd.furniture[name].footprint()
    return math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))


def seat_for(satd: SatdMap, desk: str, taken: list[tuple[float, float]]) -> tuple[float, float]:
    """Where a person at `desk` stands: beside the desk near its front, clear of the approach pose.

    Candidates go left/right of the desk, then further out; the first one inside the room,
    clear of obstacles, of the robot's approach pose and of other people wins.
    """
    f = satd.furniture[desk]
    cx, cy, th = f.pose
    w, d, _ = f.size
    fx, fy, lx, ly = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
    ax, ay, _ = f.approach_pose(satd.approach_distance)
    room = satd.rooms[f.room].region
    clear = b21.RADIUS + PERSON_RADIUS + 0.25
    candidates = []
    for forward, lateral in (
        (d / 2 - 0.2, w / 2 + 0.35),
        (d / 2 + 0.5, w / 2 + 0.35),
        (d / 2 + 1.0, w / 2 + 0.1),
    ):
        for side in (1.0, -1.0):
            candidates.append(
                (cx + forward * fx + side * lateral * lx, cy + forward * fy + side * lateral * ly)
            )
    m = PERSON_RADIUS + 0.05
    for px, py in candidates:
        if not (room.x0 + m <= px <= room.x1 - m and room.y0 + m <= py <= room.y1 - m):
            continue
        if obstacle_at(satd, px, py, m) is not None or math.hypot(px - ax, py - ay) < clear:
            continue
        if all(math.hypot(px - qx, py - qy) >= 2 * PERSON_RADIUS + 0.1 for qx, qy in taken):
            return (px, py)
    return candidates[0]
