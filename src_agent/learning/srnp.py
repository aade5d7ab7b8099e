"""Structured reactive navigation plans (book §3.3.2, §5.3) and the library of learned ones.

An SRNP is a default navigation plan (hand the task to the MDP navigation system) plus subplans
that overwrite the default behaviour while they are active. A subplan is active while the robot
is inside its activation region; it contributes path constraints (intermediate goal points for
the MDP problem) and parameterizations p ← v of the subsymbolic navigation system, which are set
on entering the region and reset on leaving it. Each subplan carries its justification, the
behaviour flaw it is meant to remove, and the name of the transformation rule that inserted it.

The macro expansion that the plan interpreter performs is split in two here: `path_constraints`
collects the intermediate goal points in the order of travel, and `policy` / `parameters_at`
say what the concurrent "set on entry, reset on exit" processes amount to.

Plain data with JSON forms; no middleware.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from modules.colli.nav_params import ModeRegion, parameters_at, validate_parameters
from src_agent.learning.trace import Region

Point = tuple[float, float]

# Path constraints (of any subplans) closer than this are one intermediate goal.
SAME_POINT = 0.05  # m


def _point(v: Any) -> Point:
    if not isinstance(v, (list, tuple)) or len(v) != 2 or any(isinstance(c, bool) for c in v):
        raise ValueError(f"a path constraint is a point [x, y], not {v!r:.40}")
    x, y = float(v[0]), float(v[1])
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ValueError(f"a path constraint needs finite coordinates, not {v!r:.40}")
    return (x, y)


def _progress(p: Point, start: Point, goal: Point) -> float:
    """How far along the way from start to goal a point lies: how much nearer the goal than the
    start it is. The level sets are hyperbolas with the two places as foci, so a doorway next to
    the start office orders its inside point before its hallway point even where a projection
    onto the straight line from start to goal would tie them; swapping start and goal negates it."""
    return math.dist(p, start) - math.dist(p, goal)


def _fmt(v: float, decimals: int) -> str:
    return f"{v:.{decimals}f}"


def _fmt_region(v: float) -> str:
    """Region corners at up to 2 decimals but at least one, as the book prints them (10.1, 11.0)."""
    s = f"{v:.2f}"
    return s[:-1] if s.endswith("0") else s


def _fmt_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


@dataclass(frozen=True)
class Subplan:
    """A percept-driven modification of the default behaviour, active inside `region`.

    `parameters` are the parameterizations p ← v (validated here, so a plan that exists can be
    executed); `justification` names the flaw the subplan removes; `rule` the rule that inserted it.
    """

    name: str
    region: Region
    path_constraints: tuple[Point, ...] = ()
    parameters: tuple[tuple[str, Any], ...] = ()
    justification: str = ""
    rule: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"a subplan needs a name, not {self.name!r:.40}")
        if not isinstance(self.region, Region):
            raise ValueError(f"subplan {self.name}: region must be a Region, not {self.region!r:.40}")
        object.__setattr__(self, "path_constraints", tuple(_point(p) for p in self.path_constraints))
        pairs = tuple(self.parameters)
        if any(not isinstance(p, (list, tuple)) or len(p) != 2 for p in pairs):
            raise ValueError(f"subplan {self.name}: parameterizations are (parameter, value) pairs")
        names = [p for p, _ in pairs]
        if len(set(names)) != len(names):
            raise ValueError(f"subplan {self.name}: a parameter is set twice in {names}")
        try:
            checked = validate_parameters(dict(pairs))
        except ValueError as exc:
            raise ValueError(f"subplan {self.name}: {exc}") from None
        object.__setattr__(self, "parameters", tuple(checked.items()))

    def oriented(self, start: Point, goal: Point) -> list[Point]:
        """The path constraints in their given order, reversed if the last one comes earlier on the
        way (a doorway's pair is traversed from either side)."""
        pts = list(self.path_constraints)
        if len(pts) > 1 and _progress(pts[-1], start, goal) < _progress(pts[0], start, goal):
            pts.reverse()
        return pts

    def rpl(self, indent: str = "    ") -> str:
        r = self.region
        lines = [
            f"{indent}({self.name} (REGION {' '.join(_fmt_region(c) for c in (r.x0, r.y0, r.x1, r.y1))})"
        ]
        if self.path_constraints:
            pts = " ".join(f"({_fmt(x, 2)} {_fmt(y, 2)})" for x, y in self.path_constraints)
            lines.append(f"{indent}  (PATH-CONSTRAINTS {pts})")
        if self.parameters:
            ps = " ".join(f"({p} ← {_fmt_value(v)})" for p, v in self.parameters)
            lines.append(f"{indent}  (PARAMETERIZATIONS {ps})")
        if self.justification:
            lines.append(f"{indent}  (JUSTIFICATION {json.dumps(self.justification, ensure_ascii=False)})")
        if self.rule:
            lines.append(f"{indent}  (RULE {self.rule})")
        return "\n".join(lines) + ")"

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "region": self.region.to_json(),
            "path_constraints": [list(p) for p in self.path_constraints],
            "parameters": dict(self.parameters),
            "justification": self.justification,
            "rule": self.rule,
        }

    @classmethod
    def from_json(cls, d: Any) -> Subplan:
        if not isinstance(d, dict):
            raise ValueError(f"a subplan is an object, not {d!r:.40}")
        name = d.get("name")
        params = d.get("parameters", {})
        constraints = d.get("path_constraints", [])
        if not isinstance(params, dict):
            raise ValueError(f"subplan {name}: parameters must be an object of parameter: value")
        if not isinstance(constraints, list):
            raise ValueError(f"subplan {name}: path_constraints must be a list of [x, y]")
        for key in ("justification", "rule"):
            if not isinstance(d.get(key, ""), str):
                raise ValueError(f"subplan {name}: {key} must be a string")
        if "region" not in d:
            raise ValueError(f"subplan {name}: no region")
        try:
            return cls(
                name=name,  # type: ignore[arg-type]  # checked by __post_init__
                region=Region.from_json(d["region"]),
                path_constraints=tuple(_point(p) for p in constraints),
                parameters=tuple(params.items()),
                justification=d.get("justification", ""),
                rule=d.get("rule", ""),
            )
        except TypeError as exc:  # e.g. a coordinate that is null
            raise ValueError(f"subplan {name}: {exc}") from None


@dataclass(frozen=True)
class Srnp:
    """The plan for one navigation task: the default MDP navigation plus subplans. Immutable, so
    the original and the revised plan of a test can be run alternately side by side."""

    start: str
    goal: str
    subplans: tuple[Subplan, ...] = ()
    version: int = 0

    @property
    def task(self) -> str:
        return f"{self.start}->{self.goal}"

    def with_subplan(self, sp: Subplan) -> Srnp:
        """The revised plan: this one with `sp` added (the revise step's output)."""
        return Srnp(self.start, self.goal, (*self.subplans, sp), self.version + 1)

    def path_constraints(self, start_xy: Point, goal_xy: Point) -> list[Point]:
        """The expansion's first part: all subplans' path constraints as intermediate goal points
        for the MDP navigation problem, in the order the robot reaches them from start to goal."""
        groups = [sp.oriented(start_xy, goal_xy) for sp in self.subplans if sp.path_constraints]
        groups.sort(key=lambda pts: sum(_progress(p, start_xy, goal_xy) for p in pts) / len(pts))
        out: list[Point] = []
        for p in (p for pts in groups for p in pts):
            if all(math.dist(q, p) >= SAME_POINT for q in out):  # two subplans' shared point: one goal
                out.append(p)
        return out

    def policy(self) -> list[tuple[Region, dict[str, Any]]]:
        """The parameterizations with their activation regions, in plan order (subplans that only
        constrain the path have none and are left out)."""
        return [(sp.region, dict(sp.parameters)) for sp in self.subplans if sp.parameters]

    def colli_subplans(self) -> list[ModeRegion]:
        """The parameterizations as colli executes them with a goto (its `subplans` argument):
        colli sets them when the robot enters a region and resets them when it leaves."""
        return [
            ModeRegion(sp.name, sp.region.to_json(), dict(sp.parameters))
            for sp in self.subplans
            if sp.parameters
        ]

    def parameters_at(self, x: float, y: float, default: Mapping[str, Any]) -> dict[str, Any]:
        """What the concurrent "set on entry, reset on exit" processes amount to at (x, y)
        (`modules.colli.nav_params.parameters_at`: the inner region wins, of equal ones the later)."""
        return parameters_at(self.colli_subplans(), x, y, default)

    def rpl(self) -> str:
        """The plan printed in the book's style (§5.3)."""
        head = f"(NAVIGATE-TO {self.goal} :FROM {self.start}\n  (DEFAULT-PLAN (MDP-NAVIGATION))"
        if not self.subplans:
            return head + ")"
        body = "\n".join(sp.rpl() for sp in self.subplans)
        return f"{head}\n  (SUBPLANS\n{body}))"

    def to_json(self) -> dict[str, Any]:
        return {
            "start": self.start,
            "goal": self.goal,
            "version": self.version,
            "subplans": [sp.to_json() for sp in self.subplans],
        }

    @classmethod
    def from_json(cls, d: Any) -> Srnp:
        """Raises ValueError naming the malformed field."""
        if not isinstance(d, dict):
            raise ValueError(f"malformed SRNP: an SRNP is an object, not {d!r:.40}")
        for key in ("start", "goal"):
            if not isinstance(d.get(key), str) or not d[key]:
                raise ValueError(f"malformed SRNP: {key} must be a place name, not {d.get(key)!r:.40}")
        version = d.get("version", 0)
        if not isinstance(version, int) or isinstance(version, bool) or version < 0:
            raise ValueError(f"malformed SRNP: version must be a count, not {version!r:.40}")
        subplans = d.get("subplans", [])
        if not isinstance(subplans, list):
            raise ValueError("malformed SRNP: subplans must be a list")
        parsed = []
        for i, sp in enumerate(subplans):
            try:
                parsed.append(Subplan.from_json(sp))
            except (ValueError, TypeError) as exc:
                raise ValueError(f"malformed SRNP {d['start']}->{d['goal']}: subplan {i}: {exc}") from None
        return cls(d["start"], d["goal"], tuple(parsed), version)


def atomic_write_json(path: Path, data: Any) -> None:
    """Write JSON so that a reader sees the old file or the new one, never half of one: a temp
    file in the same directory (same file system), flushed, then renamed over the old one."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2, ensure_ascii=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


class PlanLibraryError(ValueError):
    """The plan library file cannot be read; callers report it and use the default plan."""


class PlanLibrary:
    """The learned plans, one per navigation task ("start->goal"), kept in one JSON file."""

    def __init__(self, path: str | os.PathLike[str], plans: Mapping[str, Srnp] | None = None) -> None:
        self.path = Path(path)
        self._plans: dict[str, Srnp] = dict(plans or {})

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> PlanLibrary:
        """A missing file is an empty library; a corrupt one raises PlanLibraryError naming it."""
        p = Path(path)
        try:
            text = p.read_text(encoding="utf-8")
        except FileNotFoundError:
            return cls(p)
        except OSError as exc:
            raise PlanLibraryError(f"plan library {p}: cannot read: {exc.strerror or exc}") from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise PlanLibraryError(f"plan library {p}: not JSON: {exc}") from None
        plans = data.get("plans") if isinstance(data, dict) else None
        if not isinstance(plans, dict):
            raise PlanLibraryError(f'plan library {p}: expected an object with "plans": {{"start->goal": …}}')
        out: dict[str, Srnp] = {}
        for key, d in plans.items():
            try:
                srnp = Srnp.from_json(d)
            except ValueError as exc:
                raise PlanLibraryError(f"plan library {p}: {key}: {exc}") from None
            if srnp.task != key:
                raise PlanLibraryError(f"plan library {p}: the plan filed under {key} is for {srnp.task}")
            out[key] = srnp
        return cls(p, out)

    def get(self, start: str, goal: str) -> Srnp | None:
        return self._plans.get(f"{start}->{goal}")

    def put(self, srnp: Srnp) -> None:
        self._plans[srnp.task] = srnp

    def tasks(self) -> list[str]:
        return sorted(self._plans)

    def save(self) -> None:
        atomic_write_json(self.path, {"plans": {k: self._plans[k].to_json() for k in self.tasks()}})
