"""The planner process: value-iteration navigation functions on the A-wing grid (book §2.3.1, §5.1).

Services:

* `srv/plan` {start: [x, y], goal: [x, y, theta|null] or place: NAME (a name of the map, as
  `SatdMap.resolve_pose` resolves it: an exhibit at its presentation pose), via: [[x, y], ...],
  values: bool} →
  {reachable, cost, path: [[x, y], ...], stages}. With `values`, `stages` holds one entry per
  navigation function (via-points first, the goal last): {rows, cols, resolution, origin,
  goal, radius, data, target}, `data` the float32 cost-to-go grid (row-major, rows = y, inf =
  unreachable), `target` the bit-packed mask of the stage's destination cells (what "reached"
  means), `radius` the via-point radius (0 for the goal). The collision avoidance follows them.
* `srv/cost` {from: [x, y], to: [[x, y], ...]} → {costs: [metres | null]}: travel costs for the
  scheduler, from one value iteration seeded at `from` (the grid graph is symmetric).

Sim time: while a navigation plan is being computed the planner does not report progress, so
the world holds sim time for it (it is one of the world's critical modules): at `--speed 20` a
0.3 s plan would otherwise cost the robot 6 sim s standing, and a plan with more via-points
(a learned SRNP's path constraints) would look slower than it is. Idle, it reports on every
clock tick.

Door beliefs: it registers for all doors at the door estimator (again whenever the estimator
comes back), follows their `DoorState`s, draws the believed leaves into the grid and publishes
`rhino/planner/replan` (`Replan`) when a belief changes what it plans with. Doors never seen
count as passable. The map comes from `maps/<map>.yaml` directly.

Threads: a 20-via plan computes for ~2 s, so `plan` and `cost` run on worker threads of their
own (`Bus.serve(worker=...)`, bounded queues: a full one answers "busy"); the loop only follows
the door beliefs and sends the heartbeat, which four parallel 20-via plans on the loop once
delayed past the HLI's 3 s. Each worker owns a `Planner` (grid, caches) that no other thread
touches; the loop publishes the beliefs as one immutable snapshot (version, angles, states),
which a worker takes at the start of each request and rebuilds its grid from when the version
has changed.
"""

from __future__ import annotations

import logging
import math
import time
from collections import OrderedDict
from dataclasses import dataclass
from typing import Any

import numpy as np

from maps.satd import SatdMap, resolve_place
from modules.planner.navfn import NavFn, Plan, Planner, PlannerParams
from tcx import keys, topics
from tcx.messages import DoorState, Replan
from tcx.module import Module
from tcx.params import MAP, Param

log = logging.getLogger(__name__)

START_RADIUS = 0.5  # m: a start estimate inside the inflated border still counts (it can drive out)
CACHE = 8
PLAN_QUEUE = 4  # plan requests waiting for the plan worker before "busy" (each may take ~2 s)
COST_QUEUE = 8  # cost requests waiting for the cost worker (one value iteration each, ~60 ms)


@dataclass(frozen=True)
class Beliefs:
    """The door beliefs as the loop last took them: replaced whole, never changed in place."""

    version: int
    angles: dict[str, float]
    states: dict[str, str]


class Planning:
    """A worker thread's planner and its cache; only that thread touches them."""

    def __init__(self, satd: SatdMap, params: PlannerParams) -> None:
        self.planner = Planner(satd, params)
        self.version = 0
        self.cache: OrderedDict[tuple, Any] = OrderedDict()

    def sync(self, beliefs: Beliefs) -> None:
        """Plan with `beliefs` from now on (the grid is rebuilt only when they changed)."""
        if beliefs.version != self.version:
            self.planner.set_door_beliefs(beliefs.angles)
            self.version = beliefs.version
            self.cache.clear()

    def cached(self, key: tuple, make: Any) -> Any:
        value = self.cache.get(key)
        if value is None:
            value = self.cache[key] = make()
            while len(self.cache) > CACHE:
                self.cache.popitem(last=False)
        self.cache.move_to_end(key)
        return value


def _point(value: Any, what: str, n: tuple[int, ...] = (2,)) -> list[float | None]:
    if not isinstance(value, (list, tuple)) or len(value) not in n:
        raise ValueError(f"{what} must be a list of {' or '.join(map(str, n))} numbers")
    out: list[float | None] = []
    for i, v in enumerate(value):
        if v is None and i == 2:
            out.append(None)
            continue
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise ValueError(f"{what} must hold finite numbers")
        out.append(float(v))
    return out


class PlannerNode(Module):
    """Navigation plans (value iteration) to destinations through via-points, and travel costs."""

    NAME = "planner"
    PARAMS = {
        "map": MAP,
        "resolution": Param(0.1, min=0.02, max=0.5, doc="m per cell of the navigation grid (read at start)"),
        "angle_change": Param(
            math.radians(10.0), min=0.0, max=math.pi, doc="rad a door must swing to be planned with anew"
        ),
    }

    def setup(self) -> None:
        self.satd = SatdMap.load(self.params["map"])
        params = PlannerParams(resolution=float(self.params["resolution"]))
        self._planning = Planning(self.satd, params)  # the plan worker's
        self._costing = Planning(self.satd, params)  # the cost worker's
        self.beliefs: dict[str, tuple[str, float]] = {}  # door -> (state, angle) planned with (loop)
        self.version = 0
        self.snapshot = Beliefs(0, {}, {})  # what the workers plan with
        self.plans = self.cost_queries = self.replans = 0
        self.plan_ms: list[float] = []  # rebound, never changed in place: the loop reads it in info()
        self._registered = False
        self._computing = 0  # navigation plans in computation (the plan worker's; the loop reads it)
        self.clock.on_tick(self._on_tick)
        self.bus.on(topics.DOOR, self._on_door)
        self.bus.serve(keys.srv(self.NAME, "plan"), self._plan, worker="plan", queue=PLAN_QUEUE)
        self.bus.serve(keys.srv(self.NAME, "cost"), self._cost, worker="cost", queue=COST_QUEUE)
        self.bus.watch_alive(self._on_alive)

    def _on_tick(self, t: float) -> None:  # on zenoh's thread: the report goes out from the loop
        if not self._computing:  # computing, it lags: the world holds sim time until it answers
            self.loop.post(lambda: self.report_progress(t))

    # ------------------------------------------------------------------ door beliefs
    def _on_alive(self, name: str, up: bool) -> None:
        if name == "door_estimator":
            if up:
                self._register()
            else:
                self._registered = False

    def _register(self, attempt: int = 0) -> None:
        def done(reply: Any) -> None:
            if reply is None or not reply.ok:
                if attempt < 20:
                    self.loop.call_later(0.5, lambda: self._register(attempt + 1))
                else:
                    log.warning(
                        "door estimator did not take the registration: %s",
                        reply.error if reply else "no reply",
                    )
                return
            self._registered = True
            doors = (reply.data or {}).get("doors") or {}
            changed = [
                name
                for name, b in doors.items()
                if isinstance(b, dict) and self._believe(name, b.get("state"), b.get("angle"))
            ]
            if changed:
                self._doors_changed(f"registered: {', '.join(sorted(changed))}")

        self.bus.call_async(
            keys.srv("door_estimator", "register"), {"client": self.NAME, "doors": "all"}, done, timeout=2.0
        )

    def _on_door(self, msg: DoorState, _key: str) -> None:
        if self._believe(msg.door, msg.state, msg.angle):
            self._doors_changed(f"door {msg.door} {msg.state} ({math.degrees(msg.angle):.0f} deg)")

    def _believe(self, door: Any, state: Any, angle: Any) -> bool:
        """Take a belief; True when it changes what the planner plans with."""
        if door not in self.satd.doors or state not in ("open", "closed", "ajar"):
            return False
        if isinstance(angle, bool) or not isinstance(angle, (int, float)) or not math.isfinite(angle):
            return False
        angle = min(max(float(angle), 0.0), math.pi / 2)
        old = self.beliefs.get(door)
        if old is not None and old[0] == state and abs(old[1] - angle) <= self.params["angle_change"]:
            return False
        self.beliefs[door] = (state, angle)
        return True

    def _doors_changed(self, reason: str) -> None:
        self.version += 1
        self.snapshot = Beliefs(
            self.version,
            {d: a for d, (_s, a) in self.beliefs.items()},
            {d: s for d, (s, _a) in self.beliefs.items()},
        )
        self.replans += 1
        log.info("replan: %s", reason)
        self.bus.send(
            topics.REPLAN, Replan(self.clock.now(), reason, {d: a for d, (_s, a) in self.beliefs.items()})
        )

    # ------------------------------------------------------------------ services
    def _plan(self, args: dict[str, Any]) -> dict[str, Any]:
        start = _point(args["start"], "start")
        if "place" in args:  # a name of the map (an exhibit: its presentation pose)
            if args.get("goal") is not None:
                raise ValueError("give goal or place, not both")
            args = {**args, "goal": list(resolve_place(self.satd, args["place"]))}
        goal = _point(args["goal"], "goal", (2, 3))
        via_arg = args.get("via") or []
        if not isinstance(via_arg, list) or len(via_arg) > 20:
            raise ValueError("via must be a list of at most 20 points")
        via = [tuple(_point(v, "via point")) for v in via_arg]
        for x, y in [start[:2], goal[:2], *via]:
            if not (
                self.satd.bounds[0] <= x <= self.satd.bounds[2]
                and self.satd.bounds[1] <= y <= self.satd.bounds[3]
            ):
                raise ValueError(f"({x:.2f}, {y:.2f}) lies outside the map")
        self._computing += 1
        try:
            return self._compute_plan(args, start, goal, via)
        finally:
            self._computing -= 1

    def _compute_plan(
        self, args: dict[str, Any], start: Any, goal: Any, via: list[tuple[float, ...]]
    ) -> dict[str, Any]:
        t0 = time.perf_counter()
        beliefs = self.snapshot
        planning = self._planning
        planning.sync(beliefs)
        key = (
            round(goal[0], 2),
            round(goal[1], 2),
            tuple((round(x, 2), round(y, 2)) for x, y in via),
            beliefs.version,
        )
        plan: Plan = planning.cached(key, lambda: planning.planner.plan((goal[0], goal[1]), via=via))
        sx, sy = start
        first = plan.stages[0]
        snapped = self._snap(first, sx, sy)
        reachable = snapped is not None
        out: dict[str, Any] = {
            "reachable": reachable,
            "cost": None,
            "path": [],
            "doors": dict(beliefs.states),
        }
        if reachable:
            out["cost"] = round(float(first.values[snapped]), 3)
            px, py = first.grid.centre(*snapped)
            path = plan.path(px, py)
            out["path"] = [
                [round(float(x), 3), round(float(y), 3)] for x, y in path[:: max(1, len(path) // 400 + 1)]
            ]
            if len(path):
                out["path"][-1] = [round(float(path[-1][0]), 3), round(float(path[-1][1]), 3)]
        if args.get("values"):
            radii = [planning.planner.params.waypoint_radius] * len(via) + [0.0]
            out["stages"] = [self._stage(nf, r) for nf, r in zip(plan.stages, radii)]
        self.plans += 1
        self.plan_ms = [*self.plan_ms[-49:], 1e3 * (time.perf_counter() - t0)]
        return out

    @staticmethod
    def _stage(nf: NavFn, radius: float) -> dict[str, Any]:
        g = nf.grid
        return {
            "rows": int(g.shape[0]),
            "cols": int(g.shape[1]),
            "resolution": g.resolution,
            "origin": [float(g.origin[0]), float(g.origin[1])],
            "goal": [float(v) for v in nf.goal_xy],
            "radius": radius,
            "data": nf.values.astype("<f4").tobytes(),
            "target": np.packbits(np.isfinite(nf.seeds)).tobytes(),
        }

    @staticmethod
    def _snap(nf: NavFn, x: float, y: float) -> tuple[int, int] | None:
        """The cell of (x, y), or the cheapest reachable one within START_RADIUS; None if none."""
        g = nf.grid
        r, c = g.cell(x, y)
        if g.inside(r, c) and math.isfinite(nf.values[r, c]):
            return (r, c)
        k = int(math.ceil(START_RADIUS / g.resolution))
        r0, c0 = max(r - k, 0), max(c - k, 0)
        win = nf.values[r0 : max(r + k + 1, 0), c0 : max(c + k + 1, 0)]
        rr, cc = np.nonzero(np.isfinite(win))
        if rr.size == 0:
            return None
        d = np.hypot(rr + r0 - r, cc + c0 - c)
        i = int(np.argmin(d))
        return (int(rr[i] + r0), int(cc[i] + c0)) if d[i] <= k else None

    def _cost(self, args: dict[str, Any]) -> dict[str, Any]:
        src = _point(args["from"], "from")
        to = args["to"]
        if not isinstance(to, list) or len(to) > 500:
            raise ValueError("'to' must be a list of at most 500 points")
        points = [_point(p, "to point") for p in to]
        beliefs = self.snapshot
        costing = self._costing
        costing.sync(beliefs)
        key = (round(src[0], 2), round(src[1], 2), beliefs.version)
        nf: NavFn = costing.cached(key, lambda: costing.planner.navfn((src[0], src[1])))
        self.cost_queries += 1
        costs: list[float | None] = []
        for x, y in points:
            cell = self._snap(nf, x, y)
            costs.append(None if cell is None else round(float(nf.values[cell]), 3))
        return {"costs": costs}

    def info(self) -> dict[str, Any]:
        return {
            "plans": self.plans,
            "cost_queries": self.cost_queries,
            "replans": self.replans,
            "registered": self._registered,
            "doors": {d: s for d, (s, _a) in self.beliefs.items()},
            "plan_ms": round(float(np.mean(self.plan_ms)), 1) if self.plan_ms else None,
        }
