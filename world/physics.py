"""The pymunk space: the robot's round body, static obstacles, door leaves, people.

Top-down 2-D physics in metres. Static boxes come from the map (everything a 1 m tall body
hits, table tops included); door leaves are kinematic segments turned about their hinges;
people are static circles while present, museum visitors kinematic circles that walk at the
velocity their last decision gave them (world/visitors.py). The robot is a dynamic circle with infinite moment
(a synchro drive turns its wheels, not its body, when it touches something); its velocity is
set every substep by the base, and the solver takes away whatever a contact forbids.

Contacts give the eight bumper segments (bearing of the contact point relative to the heading)
and, on first touch, a collision record with the kind (wall, door, furniture, person).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import pymunk

from maps import b21
from maps.satd import SatdMap
from world.geometry import PERSON_RADIUS, VISITOR_RADIUS, body_boxes, obstacle_kind

ROBOT, OBSTACLE = 1, 2
ROBOT_MASS = 120.0  # kg
LEAF_THICKNESS = 0.05
COLLISION_DEBOUNCE = 1.0  # s: touching the same object again this soon is the same collision
SEGMENT_WIDTH = 2 * math.pi / b21.BUMPER_SEGMENTS


@dataclass(frozen=True)
class Contact:
    """A new collision: the kind and name of what was hit and the bumper segment that felt it."""

    kind: str
    name: str
    bumper: int


class Physics:
    """The space and its bodies; `step` advances it and reports bumpers and new collisions."""

    def __init__(
        self, satd: SatdMap, pose: tuple[float, float, float], door_angles: dict[str, float]
    ) -> None:
        self.space = pymunk.Space()
        self.space.collision_slop = 0.002
        self.space.iterations = 10
        self._what: dict[pymunk.Shape, tuple[str, str]] = {}
        for box in body_boxes(satd):
            shape = pymunk.Poly.create_box_bb(
                self.space.static_body, pymunk.BB(box.x0, box.y0, box.x1, box.y1)
            )
            self._add_obstacle(shape, obstacle_kind(box), box.owner)
        self.door_bodies: dict[str, pymunk.Body] = {}
        self._door_sign: dict[str, float] = {}
        for name, door in satd.doors.items():
            body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
            body.position = door.hinge
            sign = -1.0 if door.side == "south" else 1.0
            body.angle = sign * door_angles[name]
            self.space.add(body)
            self._add_obstacle(
                pymunk.Segment(body, (0, 0), (door.width, 0), LEAF_THICKNESS / 2), "door", name
            )
            self.door_bodies[name] = body
            self._door_sign[name] = sign
        self.people_shapes: dict[str, pymunk.Shape] = {}
        self.visitor_bodies: dict[str, pymunk.Body] = {}

        self.robot = pymunk.Body(ROBOT_MASS, math.inf)
        self.robot.position = pose[:2]
        self.robot.angle = pose[2]
        self.robot_shape = pymunk.Circle(self.robot, b21.RADIUS)
        self.robot_shape.collision_type = ROBOT
        self.robot_shape.friction = 0.3
        self.space.add(self.robot, self.robot_shape)

        self._touching: dict[pymunk.Shape, int] = {}  # shape -> bumper segment of the contact
        self._last_touch: dict[str, float] = {}
        self._new: list[Contact] = []
        self.time = 0.0
        self.space.on_collision(
            ROBOT, OBSTACLE, begin=self._begin, pre_solve=self._pre_solve, separate=self._separate
        )

    def _add_obstacle(self, shape: pymunk.Shape, kind: str, name: str) -> None:
        shape.collision_type = OBSTACLE
        shape.friction = 0.3
        self._what[shape] = (kind, name)
        self.space.add(shape)

    # ---------------------------------------------------------------- people
    def set_people(self, spots: dict[str, tuple[float, float]]) -> None:
        """Make exactly these people (name -> position) physical obstacles."""
        for name in list(self.people_shapes):
            if name not in spots:
                shape = self.people_shapes.pop(name)
                self._touching.pop(shape, None)
                self._what.pop(shape, None)
                self.space.remove(shape)
        for name, (x, y) in spots.items():
            if name not in self.people_shapes:
                shape = pymunk.Circle(self.space.static_body, PERSON_RADIUS, (x, y))
                self._add_obstacle(shape, "person", name)
                self.people_shapes[name] = shape

    # ---------------------------------------------------------------- visitors
    def set_visitors(self, bodies: dict[str, tuple[float, float, float, float]]) -> None:
        """Make exactly these visitors (id -> x, y, vx, vy) moving obstacles: kinematic circles
        that walk on at their velocity between two calls (the robot cannot push them)."""
        for name in [n for n in self.visitor_bodies if n not in bodies]:
            body = self.visitor_bodies.pop(name)
            for shape in body.shapes:
                self._touching.pop(shape, None)
                self._what.pop(shape, None)
            self.space.remove(body, *body.shapes)
        for name, (x, y, vx, vy) in bodies.items():
            body = self.visitor_bodies.get(name)
            if body is None:
                body = pymunk.Body(body_type=pymunk.Body.KINEMATIC)
                body.position = (x, y)
                self.space.add(body)
                shape = pymunk.Circle(body, VISITOR_RADIUS)
                self._add_obstacle(shape, "person", name)
                self.visitor_bodies[name] = body
            body.position = (x, y)
            body.velocity = (vx, vy)
            self.space.reindex_shapes_for_body(body)

    # ---------------------------------------------------------------- contacts
    def _segment_of(self, arbiter: pymunk.Arbiter) -> int:
        points = arbiter.contact_point_set.points
        if points:
            p = points[0].point_a
            bearing = math.atan2(p.y - self.robot.position.y, p.x - self.robot.position.x)
        else:
            n = arbiter.normal
            bearing = math.atan2(n.y, n.x)
        rel = (bearing - self.robot.angle) % (2 * math.pi)
        return int(round(rel / SEGMENT_WIDTH)) % b21.BUMPER_SEGMENTS

    def _begin(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        other = arbiter.shapes[1]
        seg = self._segment_of(arbiter)
        self._touching[other] = seg
        kind, name = self._what.get(other, ("furniture", "?"))
        last = self._last_touch.get(name)
        if last is None or self.time - last > COLLISION_DEBOUNCE:
            self._new.append(Contact(kind, name, seg))
        self._last_touch[name] = self.time

    def _pre_solve(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        other = arbiter.shapes[1]
        self._touching[other] = self._segment_of(arbiter)
        self._last_touch[self._what.get(other, ("", "?"))[1]] = self.time

    def _separate(self, arbiter: pymunk.Arbiter, space: pymunk.Space, data: object) -> None:
        self._touching.pop(arbiter.shapes[1], None)

    def touching_doors(self) -> set[str]:
        return {self._what[s][1] for s in self._touching if self._what.get(s, ("",))[0] == "door"}

    def bumpers(self) -> list[bool]:
        out = [False] * b21.BUMPER_SEGMENTS
        for seg in self._touching.values():
            out[seg] = True
        return out

    # ---------------------------------------------------------------- stepping
    def forward_speed(self) -> float:
        """The body's velocity along its heading (what the wheels turn at)."""
        vx, vy = self.robot.velocity
        return vx * math.cos(self.robot.angle) + vy * math.sin(self.robot.angle)

    def step(self, h: float, v: float, w: float, door_rates: dict[str, float]) -> list[Contact]:
        """Advance `h` s with base velocity (v, w) and door angular rates; returns new collisions."""
        th = self.robot.angle
        self.robot.velocity = (v * math.cos(th), v * math.sin(th))
        self.robot.angular_velocity = w
        for name, rate in door_rates.items():
            self.door_bodies[name].angular_velocity = self._door_sign[name] * rate
        self._new = []
        self.space.step(h)
        self.time += h
        for name in door_rates:
            self.door_bodies[name].angular_velocity = 0.0
        return self._new

    def snap_door(self, name: str, angle: float) -> None:
        """Put a door leaf exactly at `angle` (removes integration round-off)."""
        self.door_bodies[name].angle = self._door_sign[name] * angle

    def pose(self) -> tuple[float, float, float]:
        p = self.robot.position
        return (p.x, p.y, (self.robot.angle + math.pi) % (2 * math.pi) - math.pi)

    def teleport(self, x: float, y: float, theta: float) -> None:
        """Move the body without the wheels turning (a kidnap)."""
        self.robot.position = (x, y)
        self.robot.angle = theta
        self.robot.velocity = (0.0, 0.0)
        self.space.reindex_shapes_for_body(self.robot)
