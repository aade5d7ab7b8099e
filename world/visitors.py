"""Museum visitors (book §6.2, MINERVA): crowds that only the world knows about.

A scenario's `visitors:` section (`world.scenario.VisitorSetup`) fills the museum with people who
walk from exhibit to exhibit, and a share of them are drawn to the robot: they gather around it
while it stands or presents, follow it (slower than it drives) when it moves, and now and then
step into its way. Their number follows a schedule by time of day; they come in and go out at
the map's `entrance` place. They are plain bodies of the world: the ground truth lists them, the
lasers and sonars see them (a circle of `RADIUS`, `HEIGHT` tall: above the sonar ring too) and
the robot collides with them — no module has a belief about them, so the collision avoidance
has to deal with whatever its sensors show, as MINERVA's did.

`Visitors` is plain Python and numpy (no pymunk, no bus): the world steps it (`advance`) and
hands its circles to the physics and the ray caster. Each visitor decides every `THINK` sim
seconds (a velocity it keeps until the next decision; its position moves on in between,
`positions_at`), which keeps a crowd cheap at the world's 100 Hz substeps.

Where they may go: a grid of the map's boxes that a 1.7 m person hits (walls, plinths, pillars,
the ropes of the barriers, furniture) and the door leaves at their start angles, inflated by the
radius. Routes follow a breadth-first distance field over a coarse grid (each field is computed
once per destination and kept, not checkpointed); every move is checked on a finer grid whose
free cells keep the whole body clear of every obstacle, so a visitor never enters an obstacle
and never walks through a rope (a move is at most 0.3 m, the inflated rope 0.55 m deep).
Visitors keep `KEEP` from the robot's centre by themselves (a person does not walk into a
robot; the robot may still drive into them), and `PERSONAL` space from each other when they
can.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from maps import b21
from maps.satd import SatdMap
from world.geometry import VISITOR_RADIUS
from world.scenario import VisitorSetup

RADIUS = VISITOR_RADIUS  # m: a visitor's body (physics, lasers, sonars)
HEIGHT = 1.7  # m: everything that starts below this height is in a visitor's way
THINK = 0.2  # sim s between two decisions of a visitor
CELL = 0.2  # m: the routing grid
SAFE_CELL = 0.1  # m: the grid that keeps bodies out of obstacles
ROUTE_CLEARANCE = RADIUS + 0.2  # m from a route cell's centre to the nearest obstacle
WALK = (0.8, 1.2)  # m/s, each visitor's own pace
LINGER = (20.0, 120.0)  # s in front of an exhibit
SPOT_DISTANCE = (0.6, 1.8)  # m from the plinth: where visitors look at an exhibit from
SPOT_SECTOR = math.radians(65.0)  # ... on its presentation side
SPOT_FREE = 0.9  # m kept clear around a presentation pose (the robot presents from there)
SPOTS = 6  # spots per exhibit
GATHER = (1.0, 1.8)  # m from the robot's centre: where attracted visitors stand
FOLLOW = 0.7  # share of the robot's speed an attracted visitor follows at (slower than it)
NOTICE = 8.0  # m: an attracted visitor notices the robot this close
LOSE = 12.0  # m: ... and forgets it this far away
INTEREST = (90.0, 360.0)  # s an attracted visitor stays with the robot, then walks on
BORED = (60.0, 240.0)  # s before it can be drawn to the robot again
BLOCK_EVERY = 45.0  # s: mean time of robot motion between a follower stepping into its way
BLOCK = (3.0, 8.0)  # s standing in its way (it slows the robot down; it does not stop it for good)
YIELD_AHEAD = 2.0  # m: a visitor this far ahead of a driving robot ...
YIELD_WIDTH = 0.9  # m: ... and this close to its line steps aside (unless it blocks on purpose)
ACTIVE = 2.0  # s: a robot that drove this recently still wants to get through
AHEAD = (2.0, 3.5)  # m ahead of the robot's centre
KEEP = b21.RADIUS + RADIUS + 0.25  # m: no visitor walks closer than this to the robot's centre
PERSONAL = 0.7  # m between visitors who can help it
ENTRY_GAP = 1.5  # s between two visitors coming in
EXIT = 0.6  # m from the entrance: a leaving visitor is gone
ARRIVED = 0.15  # m from a destination
LOOKAHEAD = 3  # route cells a walking visitor aims ahead
FIELDS = 96  # distance fields kept (about 25k cells, 25 kB, each on the museum)
TURNS = (0.5, -0.5, 1.0, -1.0, 1.6, -1.6)  # rad tried when the way ahead is not free
BIG = np.iinfo(np.int32).max
STATES = ("walking", "viewing", "gathering", "following", "blocking", "leaving")
_NEIGHBOURS = [(dr, dc) for dr in (-1, 0, 1) for dc in (-1, 0, 1)]
_STAY = _NEIGHBOURS.index((0, 0))
UNREACHED = 255  # a _Field's step from a cell it cannot be reached from


@dataclass
class Visitor:
    """One visitor: where it is, the velocity it decided on, and what it is doing."""

    id: str
    x: float
    y: float
    speed: float  # its own walking pace (m/s)
    attracted: bool
    state: str = "walking"
    vx: float = 0.0
    vy: float = 0.0
    exhibit: str | None = None  # the exhibit it walks to or looks at
    goal: tuple[float, float] | None = None  # where it walks to (a spot, a block spot, the entrance)
    goal_cell: tuple[int, int] | None = None
    until: float = 0.0  # the end of its lingering or blocking
    interest_until: float = 0.0  # attracted: with the robot until then
    bored_until: float = 0.0  # attracted: not drawn to the robot again before
    gather: float = 1.4  # attracted: its distance to the robot
    bearing: float = 0.0  # attracted: its side of the robot (rad, world frame)


class _Grid:
    """Cells of `cell` m over the map; a cell is free when its centre is at least `clearance`
    from every obstacle box and door leaf (and the map's bounds)."""

    def __init__(
        self,
        satd: SatdMap,
        cell: float,
        clearance: float,
        boxes: list[tuple[float, float, float, float]],
        leaves: list[tuple[float, float, float, float]],
    ) -> None:
        bx0, by0, bx1, by1 = satd.bounds
        self.x0, self.y0, self.cell = bx0, by0, cell
        self.nx, self.ny = int(math.ceil((bx1 - bx0) / cell)), int(math.ceil((by1 - by0) / cell))
        xs = bx0 + (np.arange(self.nx) + 0.5) * cell
        ys = by0 + (np.arange(self.ny) + 0.5) * cell
        inside_x = (xs >= bx0 + clearance) & (xs <= bx1 - clearance)
        inside_y = (ys >= by0 + clearance) & (ys <= by1 - clearance)
        free = inside_y[:, None] & inside_x[None, :]
        c2 = clearance * clearance
        for x0, y0, x1, y1 in boxes:
            c0, c1 = self._span(x0 - clearance, x1 + clearance, bx0, self.nx)
            r0, r1 = self._span(y0 - clearance, y1 + clearance, by0, self.ny)
            if c0 >= c1 or r0 >= r1:
                continue
            dx = np.maximum(np.maximum(x0 - xs[c0:c1], 0.0), xs[c0:c1] - x1)[None, :]
            dy = np.maximum(np.maximum(y0 - ys[r0:r1], 0.0), ys[r0:r1] - y1)[:, None]
            free[r0:r1, c0:c1] &= dx * dx + dy * dy >= c2
        for hx, hy, ex, ey in leaves:
            c0, c1 = self._span(min(hx, ex) - clearance, max(hx, ex) + clearance, bx0, self.nx)
            r0, r1 = self._span(min(hy, ey) - clearance, max(hy, ey) + clearance, by0, self.ny)
            if c0 >= c1 or r0 >= r1:
                continue
            px, py = xs[c0:c1][None, :], ys[r0:r1][:, None]
            sx, sy = ex - hx, ey - hy
            u = np.clip(((px - hx) * sx + (py - hy) * sy) / max(sx * sx + sy * sy, 1e-12), 0.0, 1.0)
            free[r0:r1, c0:c1] &= (px - hx - u * sx) ** 2 + (py - hy - u * sy) ** 2 >= c2
        self.free = free

    def _span(self, lo: float, hi: float, origin: float, n: int) -> tuple[int, int]:
        return max(int(math.floor((lo - origin) / self.cell)), 0), min(
            int(math.ceil((hi - origin) / self.cell)), n
        )

    def index(self, x: float, y: float) -> tuple[int, int]:
        return int((y - self.y0) // self.cell), int((x - self.x0) // self.cell)

    def centre(self, r: int, c: int) -> tuple[float, float]:
        return self.x0 + (c + 0.5) * self.cell, self.y0 + (r + 0.5) * self.cell

    def ok(self, x: float, y: float) -> bool:
        r, c = self.index(x, y)
        return 0 <= r < self.ny and 0 <= c < self.nx and bool(self.free[r, c])


class _Field:
    """Breadth-first steps (8-connected) to one route cell: each cell's step toward it, one byte a
    cell (an index into _NEIGHBOURS, UNREACHED off its component). A world keeps FIELDS of them
    and meets new goals all day (the robot's places), so their size is the world's memory growth."""

    def __init__(self, free: np.ndarray, goal: tuple[int, int]) -> None:
        ny, nx = free.shape
        dist = np.full((ny, nx), BIG, dtype=np.int32)
        dist[goal] = 0
        front = np.zeros((ny, nx), dtype=bool)
        front[goal] = True
        step = 0
        while True:
            grown = front.copy()
            grown[1:, :] |= front[:-1, :]
            grown[:-1, :] |= front[1:, :]
            wide = grown.copy()
            wide[:, 1:] |= grown[:, :-1]
            wide[:, :-1] |= grown[:, 1:]
            new = wide & free & (dist == BIG)
            if not new.any():
                break
            step += 1
            dist[new] = step
            front = new
        rows, cols = np.mgrid[0:ny, 0:nx]
        # ties between equally many steps go to the neighbour nearest the goal (straighter routes)
        score = np.where(dist < BIG, dist + 1e-4 * np.hypot(rows - goal[0], cols - goal[1]), np.inf)
        padded = np.pad(score, 1, constant_values=np.inf)
        best = np.full((ny, nx), np.inf)
        step_to = np.full((ny, nx), _STAY, dtype=np.uint8)
        for k, (dr, dc) in enumerate(_NEIGHBOURS):
            cand = padded[1 + dr : 1 + dr + ny, 1 + dc : 1 + dc + nx]
            better = cand < best
            best = np.where(better, cand, best)
            step_to[better] = k
        step_to[dist == BIG] = UNREACHED
        self.step_to = step_to

    def reachable(self, r: int, c: int) -> bool:
        return bool(self.step_to[r, c] != UNREACHED)

    def ahead(self, r: int, c: int, steps: int) -> tuple[int, int]:
        for _ in range(steps):
            dr, dc = _NEIGHBOURS[self.step_to[r, c]]
            r, c = r + dr, c + dc
        return r, c


@dataclass
class _Robot:
    x: float
    y: float
    theta: float
    v: float


@dataclass
class Visitors:
    """The visitors of one world: their schedule, bodies and behaviour (see the module doc)."""

    satd: SatdMap
    setup: VisitorSetup
    seed: int = 0
    people: list[Visitor] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.rng = np.random.default_rng([self.seed, self.setup.seed_offset, 0x76697369])
        boxes = [(b.x0, b.y0, b.x1, b.y1) for b in self.satd.boxes() if b.z0 < HEIGHT]
        leaves = []
        for name, door in self.satd.doors.items():
            ex, ey = door.leaf_end(self._door_angle(name))
            leaves.append((door.hinge[0], door.hinge[1], ex, ey))
        self.route = _Grid(self.satd, CELL, ROUTE_CLEARANCE, boxes, leaves)
        # a centre in a free safe cell keeps the whole body RADIUS clear wherever in the cell it is
        self.safe = _Grid(self.satd, SAFE_CELL, RADIUS + SAFE_CELL * math.sqrt(0.5) + 0.01, boxes, leaves)
        self.entrance = self.setup.entrance_pose
        self._fields: OrderedDict[tuple[int, int], _Field] = OrderedDict()
        self.entrance_cell = self._route_cell(*self.entrance)
        if self.entrance_cell is None:
            raise ValueError(f"visitors: no free floor near the entrance {self.setup.entrance!r}")
        reach = self._field(self.entrance_cell)
        self.spots = self._spots(reach)
        if not self.spots:
            raise ValueError(f"visitors: no exhibit of map {self.satd.name} can be looked at from the floor")
        self.t_think = -math.inf
        self.next_entry = 0.0
        self.serial = 0
        self.blocker: str | None = None
        self.robot_active_until = -math.inf  # the robot drove lately: visitors in its way step aside
        self.entered = self.left = 0

    def __getstate__(self) -> dict[str, Any]:
        """Checkpoints leave the distance fields out (they are computed again when needed)."""
        return {**self.__dict__, "_fields": OrderedDict()}

    def _door_angle(self, name: str) -> float:
        door = self.satd.doors[name]
        return self.satd.door_open if door.p_open >= 0.5 else self.satd.door_closed

    # ================================================================ where visitors may be
    def _route_cell(self, x: float, y: float) -> tuple[int, int] | None:
        """The free route cell of (x, y), or the nearest one within 1 m."""
        r, c = self.route.index(x, y)
        k = int(math.ceil(1.0 / CELL))
        best: tuple[float, tuple[int, int]] | None = None
        for dr in range(-k, k + 1):
            for dc in range(-k, k + 1):
                rr, cc = r + dr, c + dc
                if 0 <= rr < self.route.ny and 0 <= cc < self.route.nx and self.route.free[rr, cc]:
                    d = dr * dr + dc * dc
                    if best is None or d < best[0]:
                        best = (d, (rr, cc))
        return None if best is None else best[1]

    def _field(self, cell: tuple[int, int]) -> _Field:
        f = self._fields.get(cell)
        if f is None:
            f = self._fields[cell] = _Field(self.route.free, cell)
            while len(self._fields) > FIELDS:
                self._fields.popitem(last=False)
        self._fields.move_to_end(cell)
        return f

    def _spots(self, reach: _Field) -> dict[str, list[tuple[float, float]]]:
        """Per exhibit, up to SPOTS places on the floor to look at it from: reachable from the
        entrance, SPOT_DISTANCE from its plinth on its presentation side, clear of the robot's
        presentation pose, apart from each other."""
        out: dict[str, list[tuple[float, float]]] = {}
        g = self.route
        for name, ex in self.satd.exhibits.items():
            x0, y0, x1, y1 = ex.footprint()
            cx, cy = ex.pose
            px, py, _ = ex.presentation
            facing = math.atan2(py - cy, px - cx)
            lo, hi = SPOT_DISTANCE
            c0, c1 = g._span(x0 - hi, x1 + hi, g.x0, g.nx)
            r0, r1 = g._span(y0 - hi, y1 + hi, g.y0, g.ny)
            candidates = []
            for r in range(r0, r1):
                for c in range(c0, c1):
                    if not (g.free[r, c] and reach.reachable(r, c)):
                        continue
                    x, y = g.centre(r, c)
                    d = math.hypot(max(x0 - x, 0.0, x - x1), max(y0 - y, 0.0, y - y1))
                    off = abs((math.atan2(y - cy, x - cx) - facing + math.pi) % (2 * math.pi) - math.pi)
                    if lo <= d <= hi and off <= SPOT_SECTOR and math.hypot(x - px, y - py) >= SPOT_FREE:
                        candidates.append((x, y))
            chosen: list[tuple[float, float]] = []
            for i in self.rng.permutation(len(candidates)):
                x, y = candidates[int(i)]
                if all(math.hypot(x - qx, y - qy) >= PERSONAL for qx, qy in chosen):
                    chosen.append((x, y))
                if len(chosen) == SPOTS:
                    break
            if chosen:
                out[name] = chosen
        return out

    # ================================================================ the schedule
    def wanted(self, clock_seconds: float) -> int:
        return self.setup.count_at(clock_seconds)

    def inside(self) -> list[Visitor]:
        """The visitors who are not on their way out."""
        return [v for v in self.people if v.state != "leaving"]

    def populate(self, t: float, clock_seconds: float) -> None:
        """At the start: as many visitors as the schedule wants, each looking at an exhibit."""
        for _ in range(self.wanted(clock_seconds)):
            name = self._pick_exhibit(None)
            x, y = self._free_spot(name)
            v = self._new_visitor(x, y)
            v.state, v.exhibit = "viewing", name
            v.until = t + float(self.rng.uniform(0.0, LINGER[1]))
            self.people.append(v)

    def _new_visitor(self, x: float, y: float) -> Visitor:
        self.serial += 1
        return Visitor(
            f"visitor-{self.serial}",
            x,
            y,
            speed=float(self.rng.uniform(*WALK)),
            attracted=bool(self.rng.random() < self.setup.attracted),
            gather=float(self.rng.uniform(*GATHER)),
        )

    def _follow_schedule(self, t: float, clock_seconds: float) -> None:
        want = self.wanted(clock_seconds)
        inside = self.inside()
        if len(inside) > want:
            for i in self.rng.choice(len(inside), size=len(inside) - want, replace=False):
                self._leave(inside[int(i)])
        elif len(inside) < want:
            leaving = [v for v in self.people if v.state == "leaving"]
            for v in leaving[: want - len(inside)]:  # someone on the way out stays after all
                self._walk_to_exhibit(v, t)
            if len(self.inside()) < want and t >= self.next_entry:
                ex, ey = self.entrance
                if all(math.hypot(v.x - ex, v.y - ey) >= PERSONAL for v in self.people):
                    v = self._new_visitor(ex, ey)
                    self._walk_to_exhibit(v, t)
                    self.people.append(v)
                    self.entered += 1
                    self.next_entry = t + ENTRY_GAP

    def _leave(self, v: Visitor) -> None:
        if self.blocker == v.id:
            self.blocker = None
        v.state, v.exhibit = "leaving", None
        v.goal, v.goal_cell = self.entrance, self.entrance_cell

    # ================================================================ choices
    def _pick_exhibit(self, current: str | None) -> str:
        names = [n for n in self.spots if n != current] or list(self.spots)
        return names[int(self.rng.integers(len(names)))]

    def _free_spot(self, name: str) -> tuple[float, float]:
        """One of the exhibit's spots, preferably one no visitor stands at or walks to."""
        spots = self.spots[name]
        taken = [v.goal if v.state == "walking" and v.goal else (v.x, v.y) for v in self.people]
        order = [spots[int(i)] for i in self.rng.permutation(len(spots))]
        for x, y in order:
            if all(math.hypot(x - qx, y - qy) >= PERSONAL for qx, qy in taken):
                return (x, y)
        return order[0]

    def _walk_to_exhibit(self, v: Visitor, t: float) -> None:
        if self.blocker == v.id:
            self.blocker = None
        name = self._pick_exhibit(v.exhibit)
        goal = self._free_spot(name)
        v.state, v.exhibit, v.goal = "walking", name, goal
        v.goal_cell = self.route.index(*goal)

    # ================================================================ stepping
    def due(self, t: float) -> bool:
        """Whether the visitors decide anew at sim time t (`advance` does nothing before)."""
        return t + 1e-9 >= self.t_think + THINK

    def advance(self, t: float, clock_seconds: float, robot: tuple[float, float, float, float]) -> bool:
        """Called as sim time passes (robot: x, y, theta, forward speed); True when the visitors
        decided anew (their velocities changed: the physics takes them again)."""
        if not self.due(t):
            return False
        dt = 0.0 if self.t_think == -math.inf else t - self.t_think
        self.t_think = t
        for v in self.people:  # the move decided last time is done now
            v.x += v.vx * dt
            v.y += v.vy * dt
        gone = [v for v in self.people if v.state == "leaving" and self._at(v, self.entrance, EXIT)]
        for v in gone:
            self.people.remove(v)
            self.left += 1
        self._follow_schedule(t, clock_seconds)
        r = _Robot(*robot)
        if r.v > 0.05:
            self.robot_active_until = t + ACTIVE
        if r.v > 0.15 and self.blocker is None:
            self._step_in_the_way(t, r)
        n = len(self.people)
        pushes = self._pushes(np.array([[v.x, v.y] for v in self.people]).reshape(-1, 2))
        paces = self.rng.uniform(0.9, 1.1, n)
        turns = self.rng.normal(0.0, 0.12, n)
        for i, v in enumerate(self.people):
            self._decide(v, t, r, float(paces[i]) * v.speed, float(turns[i]), pushes[i])
        return True

    @staticmethod
    def _pushes(pos: np.ndarray) -> list[tuple[float, float]]:
        """Per visitor, a push (m/s) away from everyone closer than PERSONAL."""
        n = len(pos)
        if n < 2:
            return [(0.0, 0.0)] * n
        d = pos[None, :, :] - pos[:, None, :]  # d[i, j] = j - i
        dist = np.hypot(d[..., 0], d[..., 1])
        near = (dist < PERSONAL) & (dist > 1e-9)
        if not near.any():
            return [(0.0, 0.0)] * n
        weight = np.where(near, (PERSONAL - dist) / PERSONAL / np.maximum(dist, 1e-9), 0.0)
        push = -0.6 * (weight[..., None] * d).sum(axis=1)
        return [(float(x), float(y)) for x, y in push]

    def positions_at(self, t: float) -> np.ndarray:
        """(N, 2) centres at sim time t (each on its way since the last decision)."""
        if not self.people:
            return np.zeros((0, 2))
        dt = max(0.0, t - self.t_think) if self.t_think != -math.inf else 0.0
        return np.array([[v.x + v.vx * dt, v.y + v.vy * dt] for v in self.people])

    def bodies(self) -> dict[str, tuple[float, float, float, float]]:
        """id -> (x, y, vx, vy) as decided last: what the physics moves."""
        return {v.id: (v.x, v.y, v.vx, v.vy) for v in self.people}

    def truth(self, t: float) -> list[dict[str, Any]]:
        pos = self.positions_at(t)
        return [
            {
                "id": v.id,
                "pose": [round(float(x), 3), round(float(y), 3)],
                "state": v.state,
                "attracted": v.attracted,
            }
            for v, (x, y) in zip(self.people, pos)
        ]

    # ================================================================ one visitor's decision
    def _decide(
        self, v: Visitor, t: float, r: _Robot, speed: float, turn: float, push: tuple[float, float]
    ) -> None:
        target: tuple[float, float] | None = None
        d_robot = math.hypot(v.x - r.x, v.y - r.y)
        if v.state == "leaving":
            target = self._route_target(v, self.entrance)
        elif v.state in ("gathering", "following", "blocking"):
            if t >= v.interest_until or d_robot > LOSE:
                v.bored_until = t + float(self.rng.uniform(*BORED))
                self._walk_to_exhibit(v, t)
                target = self._route_target(v, v.goal)
            else:
                target, speed = self._with_robot(v, t, r, speed)
        elif v.attracted and t >= v.bored_until and d_robot <= NOTICE:
            v.state = "gathering"
            v.interest_until = t + float(self.rng.uniform(*INTEREST))
            v.bearing = math.atan2(v.y - r.y, v.x - r.x)
            target, speed = self._with_robot(v, t, r, speed)
        elif v.state == "viewing":
            if t >= v.until:
                self._walk_to_exhibit(v, t)
                target = self._route_target(v, v.goal)
        else:  # walking
            assert v.goal is not None
            if self._at(v, v.goal, ARRIVED):
                v.state, v.until = "viewing", t + float(self.rng.uniform(*LINGER))
            else:
                target = self._route_target(v, v.goal)
        if v.state != "blocking" and t < self.robot_active_until:
            aside = self._aside(v, r)
            if aside is not None:
                target, speed = aside, v.speed
        self._move(v, target, speed, turn, push, r)

    def _aside(self, v: Visitor, r: _Robot) -> tuple[float, float] | None:
        """Where a visitor in the driving robot's way steps to: off its line, to the nearer side
        (the other one when that is not free); None when it is not in the way."""
        c, s = math.cos(r.theta), math.sin(r.theta)
        dx, dy = v.x - r.x, v.y - r.y
        along, lateral = dx * c + dy * s, -dx * s + dy * c
        if not (0.0 < along < YIELD_AHEAD and abs(lateral) < YIELD_WIDTH):
            return None
        first = 1.0 if lateral >= 0.0 else -1.0
        for side in (first, -first):
            shift = side * (YIELD_WIDTH + 0.1) - lateral
            x, y = v.x - shift * s, v.y + shift * c
            if self._clear(v.x, v.y, x, y):
                return (x, y)
        return None

    def _with_robot(
        self, v: Visitor, t: float, r: _Robot, speed: float
    ) -> tuple[tuple[float, float] | None, float]:
        """An attracted visitor: its place by the robot (or in its way), and its pace."""
        moving = r.v > 0.15
        if v.state == "blocking":
            if t >= v.until:
                self.blocker = None
                v.state = "following" if moving else "gathering"
            else:
                assert v.goal is not None
                return (None if self._at(v, v.goal, ARRIVED) else self._direct_or_route(v, v.goal, r)), speed
        if moving:
            v.state = "following"
            v.bearing = math.atan2(v.y - r.y, v.x - r.x)  # it trails behind where it is
            speed = min(speed, FOLLOW * r.v)
        else:
            v.state = "gathering"
        spot = self._gather_spot(v, r)
        if spot is None or self._at(v, spot, ARRIVED / 3):  # where it meant to stand: GATHER holds
            return None, speed
        return self._direct_or_route(v, spot, r), speed

    def _step_in_the_way(self, t: float, r: _Robot) -> None:
        """Now and then (every BLOCK_EVERY s of driving, on average) one of the robot's followers
        who can get there before it stands in its way (MINERVA's crowd: people who want to see
        what it does when it cannot go on)."""
        followers = [v for v in self.people if v.state in ("gathering", "following")]
        if not followers:
            return
        ahead = AHEAD[1]
        spot = (r.x + ahead * math.cos(r.theta), r.y + ahead * math.sin(r.theta))
        robot_needs = ahead / max(r.v, 0.15)
        able = [v for v in followers if math.hypot(spot[0] - v.x, spot[1] - v.y) < v.speed * robot_needs]
        if not able or self.rng.random() >= THINK / BLOCK_EVERY:
            return
        ahead = float(self.rng.uniform(*AHEAD))
        spot = (r.x + ahead * math.cos(r.theta), r.y + ahead * math.sin(r.theta))
        able = [v for v in able if self.safe.ok(*spot) and self._clear(v.x, v.y, *spot)]
        if able:
            v = able[int(self.rng.integers(len(able)))]
            self.blocker = v.id
            v.state, v.goal, v.goal_cell = "blocking", spot, None
            v.until = t + float(self.rng.uniform(*BLOCK))

    def _gather_spot(self, v: Visitor, r: _Robot) -> tuple[float, float] | None:
        """Its place by the robot: `gather` m away on its side, free, in the robot's sight (not
        behind a rope or a plinth), not where another stands."""
        others = [  # where the others stand or are about to
            o.goal if o.goal is not None and o.state in ("gathering", "blocking") else (o.x, o.y)
            for o in self.people
            if o is not v and o.state in ("gathering", "following", "blocking")
        ]
        for k in range(10):
            for sign in (1.0, -1.0) if k else (1.0,):
                b = v.bearing + sign * k * math.radians(18.0)
                x, y = r.x + v.gather * math.cos(b), r.y + v.gather * math.sin(b)
                if (
                    self.safe.ok(x, y)
                    and all(math.hypot(x - ox, y - oy) >= PERSONAL for ox, oy in others)
                    and self._sight(r.x, r.y, x, y)
                ):
                    v.bearing, v.goal, v.goal_cell = b, (x, y), None
                    return v.goal
        return None

    def _direct_or_route(self, v: Visitor, goal: tuple[float, float], r: _Robot) -> tuple[float, float]:
        """Straight to a goal in sight; along a route otherwise."""
        if self._clear(v.x, v.y, *goal):
            return goal
        return self._route_target(v, goal, coarse=True)

    def _sight(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        """Nothing in the way between the robot at (x0, y0) and (x1, y1): the line from the
        robot's rim on is free floor for a visitor."""
        d = math.hypot(x1 - x0, y1 - y0)
        if d <= 1e-9:
            return True
        s = max(0.0, 1.0 - (d - b21.RADIUS) / d)
        return self._clear(x0 + (x1 - x0) * s, y0 + (y1 - y0) * s, x1, y1)

    def _clear(self, x0: float, y0: float, x1: float, y1: float) -> bool:
        n = int(math.hypot(x1 - x0, y1 - y0) / (SAFE_CELL * 1.5)) + 1
        return all(self.safe.ok(x0 + (x1 - x0) * k / n, y0 + (y1 - y0) * k / n) for k in range(1, n + 1))

    def _route_target(
        self, v: Visitor, goal: tuple[float, float] | None, coarse: bool = False
    ) -> tuple[float, float] | None:
        """The point a few route cells ahead on the way to `goal` (the goal itself at the end).

        `coarse`: a goal that moves (a place by the robot) is routed to on a 2 m lattice of
        route cells, so that the robot's wandering does not make a distance field per step."""
        if goal is None:
            return None
        if v.goal == goal and v.goal_cell is not None:
            cell = v.goal_cell
        else:
            cell = self.route.index(*goal)
            if coarse:
                k = int(round(2.0 / CELL))
                cell = (cell[0] // k * k + k // 2, cell[1] // k * k + k // 2)
        if not (0 <= cell[0] < self.route.ny and 0 <= cell[1] < self.route.nx and self.route.free[cell]):
            near = self._route_cell(*goal)
            if near is None:
                return goal
            cell = near
        f = self._field(cell)
        here = self.route.index(v.x, v.y)
        if here == cell:
            return goal
        if not (0 <= here[0] < self.route.ny and 0 <= here[1] < self.route.nx) or not f.reachable(*here):
            start = self._route_cell(v.x, v.y)  # pushed off the routes: back onto the nearest one
            return goal if start is None else self.route.centre(*start)
        ahead = f.ahead(*here, LOOKAHEAD)
        return goal if ahead == cell else self.route.centre(*ahead)

    def _move(
        self,
        v: Visitor,
        target: tuple[float, float] | None,
        speed: float,
        turn: float,
        push: tuple[float, float],
        r: _Robot,
    ) -> None:
        """Set the velocity toward `target` (None: stand) with a little wander (`turn`) and the
        push from others, kept from the robot and obstacles."""
        vx, vy = push
        if target is not None:
            dx, dy = target[0] - v.x, target[1] - v.y
            dist = math.hypot(dx, dy)
            if dist > 1e-6:
                pace = min(speed, dist / THINK)
                heading = math.atan2(dy, dx) + (turn if dist > 0.5 else 0.0)  # it arrives where it meant to
                vx, vy = vx + pace * math.cos(heading), vy + pace * math.sin(heading)
        total = math.hypot(vx, vy)
        if total > speed:  # never faster than its pace (a follower: slower than the robot)
            vx, vy = vx * speed / total, vy * speed / total
        v.vx, v.vy = self._allowed(v, vx, vy, r)

    def _allowed(self, v: Visitor, vx: float, vy: float, r: _Robot) -> tuple[float, float]:
        """The velocity, or the nearest turn of it, whose move keeps the body in free space and
        KEEP from the robot; standing still when there is none."""
        if vx == 0.0 and vy == 0.0:
            return 0.0, 0.0
        rx = r.x + r.v * math.cos(r.theta) * THINK
        ry = r.y + r.v * math.sin(r.theta) * THINK
        now = math.hypot(v.x - rx, v.y - ry)
        for turn in (0.0, *TURNS):
            c, s = math.cos(turn), math.sin(turn)
            ux, uy = vx * c - vy * s, vx * s + vy * c
            nx, ny = v.x + ux * THINK * 1.2, v.y + uy * THINK * 1.2
            if not (self.safe.ok(nx, ny) and self.safe.ok(v.x + ux * THINK * 0.6, v.y + uy * THINK * 0.6)):
                continue
            d = math.hypot(nx - rx, ny - ry)
            if d < KEEP and d < now:
                continue
            return ux, uy
        return 0.0, 0.0

    @staticmethod
    def _at(v: Visitor, goal: tuple[float, float] | None, within: float) -> bool:
        return goal is not None and math.hypot(v.x - goal[0], v.y - goal[1]) <= within
