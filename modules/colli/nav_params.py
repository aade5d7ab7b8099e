"""The navigation parameters colli takes from a plan, and the regions where they hold (book §5.3).

A structured reactive navigation plan parameterizes the subsymbolic navigation system (p ← v)
while the robot is inside a subplan's region: the travel mode, the target speed, whether the
sonars take part in obstacle avoidance, and the margin kept beyond the robot's radius. A goto
carries these as `subplans` [{name, region: [x0, y0, x1, y1], parameters: {p: v}}]; colli sets
a subplan's parameters on entering its region and resets them on leaving it, checked in every
control step. Values out of range are refused with the reason, never clipped: a clipped value
would be tested and learned as if it were the one proposed.

Plain data; no middleware.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from maps import b21
from modules.colli.travel_modes import MODES, TravelMode

MAX_SUBPLANS = 32  # a goto's regions: more is no plan a person or learner wrote


@dataclass(frozen=True)
class ParamSpec:
    """What the navigation system accepts for one parameter. Out-of-range values are refused,
    never clipped: a clipped value would be tested and learned as if it were the one proposed."""

    kind: type  # str, float or bool
    doc: str
    choices: tuple[str, ...] = ()
    low: float = 0.0
    high: float = 0.0

    def allowed(self) -> str:
        if self.kind is str:
            return "one of " + ", ".join(repr(c) for c in self.choices)
        if self.kind is bool:
            return "true or false"
        return f"a number from {self.low:g} to {self.high:g}"

    def check(self, name: str, value: Any) -> Any:
        """The value in its canonical type; ValueError naming the parameter and the allowed range."""
        if self.kind is bool:
            if isinstance(value, bool):
                return value
        elif self.kind is str:
            if isinstance(value, str) and value in self.choices:
                return value
        elif isinstance(value, (int, float)) and not isinstance(value, bool):
            v = float(value)
            if math.isfinite(v) and self.low <= v <= self.high:
                return v
        raise ValueError(f"parameter {name} must be {self.allowed()}, not {value!r:.40}")


PARAMETERS: dict[str, ParamSpec] = {
    "travel-mode": ParamSpec(str, "colli's travel mode: how cautiously it drives", choices=tuple(MODES)),
    "max-speed": ParamSpec(float, "target translational speed (m/s)", low=0.1, high=b21.MAX_SPEED),
    "sonar": ParamSpec(bool, "use the sonars for obstacle avoidance (off: lasers only)"),
    "security": ParamSpec(float, "margin beyond the robot radius colli keeps (m)", low=0.0, high=0.3),
}


def validate_parameters(params: Mapping[str, Any]) -> dict[str, Any]:
    """The parameterizations in canonical types; ValueError on an unknown parameter or a value
    the navigation system would refuse."""
    out: dict[str, Any] = {}
    for name, value in params.items():
        spec = PARAMETERS.get(name)
        if spec is None:
            raise ValueError(f"unknown navigation parameter {name!r}; known: {', '.join(PARAMETERS)}")
        out[name] = spec.check(name, value)
    return out


@dataclass(frozen=True)
class ModeRegion:
    """A subplan as colli executes it: its parameters hold inside `region` [x0, y0, x1, y1]."""

    name: str
    region: Sequence[float]
    parameters: Mapping[str, Any]

    def contains(self, x: float, y: float) -> bool:
        x0, y0, x1, y1 = self.region
        return x0 <= x <= x1 and y0 <= y <= y1

    @property
    def area(self) -> float:
        x0, y0, x1, y1 = self.region
        return (x1 - x0) * (y1 - y0)

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "region": list(self.region), "parameters": dict(self.parameters)}


def parse_subplans(value: Any) -> tuple[ModeRegion, ...]:
    """A goto's `subplans` argument, checked; ValueError saying what is wrong."""
    if value is None:
        return ()
    if not isinstance(value, (list, tuple)) or len(value) > MAX_SUBPLANS:
        raise ValueError(f"subplans must be a list of at most {MAX_SUBPLANS} {{name, region, parameters}}")
    out = []
    for i, sp in enumerate(value):
        if not isinstance(sp, Mapping) or set(sp) - {"name", "region", "parameters"}:
            raise ValueError(f"subplan {i} must be {{name, region, parameters}}, not {sp!r:.60}")
        name, region = sp.get("name"), sp.get("region")
        if not isinstance(name, str) or not 0 < len(name) <= 80:
            raise ValueError(f"subplan {i}: a name of 1 to 80 characters, not {name!r:.40}")
        if (
            not isinstance(region, (list, tuple))
            or len(region) != 4
            or not all(
                isinstance(c, (int, float)) and not isinstance(c, bool) and math.isfinite(c) for c in region
            )
            or region[0] > region[2]
            or region[1] > region[3]
        ):
            raise ValueError(f"subplan {name}: region must be [x0, y0, x1, y1] with x0 <= x1, y0 <= y1")
        params = sp.get("parameters") or {}
        if not isinstance(params, Mapping):
            raise ValueError(f"subplan {name}: parameters must be an object of parameter: value")
        try:
            checked = validate_parameters(params)
        except ValueError as exc:
            raise ValueError(f"subplan {name}: {exc}") from None
        out.append(ModeRegion(name, tuple(float(c) for c in region), checked))
    return tuple(out)


def active(subplans: Sequence[ModeRegion], x: float, y: float) -> list[ModeRegion]:
    """The subplans active at (x, y), in the order their parameters are applied: where regions
    overlap the inner (smaller) one wins, and of equal ones the later, as the process that set
    its value last."""
    hits = [(i, sp) for i, sp in enumerate(subplans) if sp.contains(x, y)]
    hits.sort(key=lambda e: (-e[1].area, e[0]))
    return [sp for _, sp in hits]


def parameters_at(
    subplans: Sequence[ModeRegion], x: float, y: float, default: Mapping[str, Any]
) -> dict[str, Any]:
    """The default parameterization overwritten by every subplan active at (x, y)."""
    out = dict(default)
    for sp in active(subplans, x, y):
        out.update(sp.parameters)
    return out


def parameterized(mode: TravelMode, params: Mapping[str, Any]) -> TravelMode:
    """`mode` with a subplan's max-speed, sonar and security (travel-mode is chosen by the caller)."""
    changes: dict[str, Any] = {}
    if "max-speed" in params:
        changes["max_speed"] = float(params["max-speed"])
    if "sonar" in params:
        changes["use_sonar"] = bool(params["sonar"])
    if "security" in params:
        changes["security"] = float(params["security"])
    return dataclasses.replace(mode, **changes) if changes else mode
