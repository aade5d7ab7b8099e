"""Regions of the plane and where a polyline path crosses them (book §4.4.2, the endogenous
event scheduler).

While the projector predicts a low-level navigation plan, the only fluents that change are
ROBOT-X and ROBOT-Y. Every trigger condition the plan waits for that depends on them alone
(IN-DOORWAY?, IN-HALLWAY?, "within 3 m of door A-120", "in room A-111") is therefore true
exactly while the robot is inside some region of the plane. The book's scheduler transforms
each such fluent network into a region, overlays the straight-line path through the
navigation plan's intermediate goal points with the regions and collects the intersections;
the result is a sequence of triples (Δt, <x, y>, {events}). This module is the geometric half
of that step: regions built from elementary conditions — numeric bounds on one coordinate
(HalfPlane), the distance to a point (Disc), axis-aligned rooms (Box) — combined with
``&``, ``|`` and ``~``, and `crossings`, which says at which arc lengths along the path the
robot enters and leaves each named region. The caller turns arc length into time with its
own speed profile (the travel mode differs per stretch), so nothing here knows about time.

How crossings are found, and why it is robust: every region can list the parameters at which
a segment meets its boundary (a composite region simply lists its parts' parameters — a
superset of where its own membership may change). Between two consecutive parameters the
membership is constant, so it is evaluated once, at the sub-interval's midpoint, and a
crossing is emitted only where it differs from the previous sub-interval's. Consequences:

- tangent touches and parameters where a composite's part boundary lies inside another part
  produce no crossing, since membership is equal on both sides;
- a path vertex lying exactly on a boundary is never itself evaluated: if the path passes
  through, the sub-intervals on either side differ and exactly one crossing is emitted at
  the vertex; if it touches and turns back, none;
- boundary parameters closer than 1e-9 m to each other or to a segment end are merged, so
  rounding cannot create a sliver sub-interval whose midpoint is evaluated on the wrong
  side; crossings of one region closer than 1e-9 m cancel in pairs;
- near-tangent lines (passing within 1e-12 m of a circle) are treated as tangent: the
  sliver chord is below anything the projector could time, and its endpoints cannot be
  computed reliably in floating point.

Membership at the path's start is the initial state, so a path that starts inside a region
yields only its exit. Boxes are half-open (x0 <= x < x1, y0 <= y < y1) so that adjacent rooms
tile the plane without overlap: a path crossing a shared wall leaves one room and enters the
next at the same arc length. Discs are open (distance < r), half-planes strict.

The module is pure Python on purpose: paths have a few dozen segments, and per-call overhead
of array libraries would dominate.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from bisect import bisect_right
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from operator import attrgetter

__all__ = [
    "EVERYWHERE",
    "NOWHERE",
    "Box",
    "Complement",
    "Crossing",
    "Disc",
    "HalfPlane",
    "Intersection",
    "Region",
    "Union",
    "arc_lengths",
    "crossings",
    "inside_at_start",
    "point_at",
]

EPS = 1e-9
"""Metres: boundary parameters and crossings closer than this are merged."""

TANGENT_EPS = 1e-12
"""Metres: a line passing a circle's boundary closer than this counts as tangent to it."""

_INF = math.inf
Bounds = tuple[float, float, float, float]
"""An axis-aligned bounding box (xmin, xmax, ymin, ymax), closed, possibly infinite."""
_PLANE: Bounds = (-_INF, _INF, -_INF, _INF)
_EMPTY: Bounds = (_INF, -_INF, _INF, -_INF)


def _num(v: float) -> str:
    return repr(float(v))


class Region(ABC):
    """A set of points of the plane: the extent of a position-dependent condition."""

    __slots__ = ()

    @abstractmethod
    def contains(self, x: float, y: float) -> bool:
        """Whether the point (x, y) is in the region."""

    @abstractmethod
    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        """Append to `out` the parameters u (any value, unsorted, possibly repeated) at which the
        line a + u (b - a) meets the boundary of the region; a != b. A superset is fine:
        callers re-check membership between consecutive parameters."""

    @abstractmethod
    def bounds(self) -> Bounds:
        """A closed axis-aligned box (xmin, xmax, ymin, ymax) containing the region."""

    def boundary_params(self, ax: float, ay: float, bx: float, by: float) -> list[float]:
        """Parameters u in the open interval (0, 1), sorted, at which the segment a -> b meets
        the region's boundary. May include tangent touches and, for composite regions, points
        where a part's boundary lies inside another part; callers re-check membership."""
        if ax == bx and ay == by:
            return []
        out: list[float] = []
        self.collect_params(ax, ay, bx, by, out)
        return sorted(u for u in out if 0.0 < u < 1.0)

    def __and__(self, other: Region) -> Region:
        return Intersection(_conjuncts(self) + _conjuncts(other))

    def __or__(self, other: Region) -> Region:
        return Union(_disjuncts(self) + _disjuncts(other))

    def __invert__(self) -> Region:
        return Complement(self)

    def _wrapped(self) -> str:
        """str(self), parenthesised if it is an infix expression."""
        return str(self)


def _conjuncts(r: Region) -> tuple[Region, ...]:
    return r.parts if isinstance(r, Intersection) else (r,)


def _disjuncts(r: Region) -> tuple[Region, ...]:
    return r.parts if isinstance(r, Union) else (r,)


@dataclass(frozen=True, slots=True)
class Disc(Region):
    """The open disc of radius r around (cx, cy): distance < r."""

    cx: float
    cy: float
    r: float

    def __post_init__(self) -> None:
        if not self.r >= 0.0:
            raise ValueError(f"disc radius must be >= 0, not {self.r!r}")

    def contains(self, x: float, y: float) -> bool:
        dx = x - self.cx
        dy = y - self.cy
        return dx * dx + dy * dy < self.r * self.r

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        dx = bx - ax
        dy = by - ay
        a = dx * dx + dy * dy
        if a == 0.0:
            return
        fx = ax - self.cx
        fy = ay - self.cy
        r = self.r
        # |f + u d|^2 = r^2. Its quarter discriminant (f.d)^2 - |d|^2 (|f|^2 - r^2) equals
        # |d|^2 r^2 - (d x f)^2 = |d|^2 (r^2 - h^2), h the line's distance from the centre;
        # computed through the cross product it does not cancel catastrophically near tangency.
        cross = dx * fy - dy * fx
        q = a * r * r - cross * cross
        fd = fx * dx + fy * dy
        near = 2.0 * r * TANGENT_EPS * a  # |d|^2 (r^2 - h^2) for h = r - TANGENT_EPS
        if q <= near:
            if q >= -near:
                out.append(-fd / a)  # the touching point
            return
        sq = math.sqrt(q)
        out.append((-fd - sq) / a)
        out.append((-fd + sq) / a)

    def bounds(self) -> Bounds:
        return (self.cx - self.r, self.cx + self.r, self.cy - self.r, self.cy + self.r)

    def __str__(self) -> str:
        return f"disc({_num(self.cx)}, {_num(self.cy)}, r={_num(self.r)})"


@dataclass(frozen=True, slots=True)
class HalfPlane(Region):
    """A strict bound on one coordinate: axis 'x' or 'y', op '<' or '>', e.g. y > 7.8."""

    axis: str
    op: str
    c: float

    def __post_init__(self) -> None:
        if self.axis not in ("x", "y"):
            raise ValueError(f"half-plane axis must be 'x' or 'y', not {self.axis!r}")
        if self.op not in ("<", ">"):
            raise ValueError(f"half-plane op must be '<' or '>', not {self.op!r}")

    def contains(self, x: float, y: float) -> bool:
        v = x if self.axis == "x" else y
        return v < self.c if self.op == "<" else v > self.c

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        if self.axis == "x":
            a, d = ax, bx - ax
        else:
            a, d = ay, by - ay
        if d != 0.0:
            out.append((self.c - a) / d)

    def bounds(self) -> Bounds:
        c = self.c
        if self.axis == "x":
            return (-_INF, c, -_INF, _INF) if self.op == "<" else (c, _INF, -_INF, _INF)
        return (-_INF, _INF, -_INF, c) if self.op == "<" else (-_INF, _INF, c, _INF)

    def __str__(self) -> str:
        return f"{self.axis} {self.op} {_num(self.c)}"

    def _wrapped(self) -> str:
        return f"({self})"


@dataclass(frozen=True, slots=True)
class Box(Region):
    """An axis-aligned rectangle, half-open: x0 <= x < x1 and y0 <= y < y1, so that adjacent
    rooms tile the plane without overlap."""

    x0: float
    x1: float
    y0: float
    y1: float

    def __post_init__(self) -> None:
        if not (self.x0 <= self.x1 and self.y0 <= self.y1):
            raise ValueError(f"box needs x0 <= x1 and y0 <= y1: {self!r}")

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x < self.x1 and self.y0 <= y < self.y1

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        dx = bx - ax
        dy = by - ay
        # Only where the line meets an edge itself (with a margin), not the edge's extension.
        if dx != 0.0:
            lo = self.y0 - EPS
            hi = self.y1 + EPS
            for c in (self.x0, self.x1):
                u = (c - ax) / dx
                if lo <= ay + u * dy <= hi:
                    out.append(u)
        if dy != 0.0:
            lo = self.x0 - EPS
            hi = self.x1 + EPS
            for c in (self.y0, self.y1):
                u = (c - ay) / dy
                if lo <= ax + u * dx <= hi:
                    out.append(u)

    def bounds(self) -> Bounds:
        return (self.x0, self.x1, self.y0, self.y1)

    def __str__(self) -> str:
        return f"box(x in [{_num(self.x0)}, {_num(self.x1)}), y in [{_num(self.y0)}, {_num(self.y1)}))"


@dataclass(frozen=True, slots=True)
class Union(Region):
    """The points in any of the parts (the empty union is NOWHERE)."""

    parts: tuple[Region, ...]

    def contains(self, x: float, y: float) -> bool:
        for p in self.parts:
            if p.contains(x, y):
                return True
        return False

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        for p in self.parts:
            p.collect_params(ax, ay, bx, by, out)

    def bounds(self) -> Bounds:
        x0, x1, y0, y1 = _EMPTY
        for p in self.parts:
            px0, px1, py0, py1 = p.bounds()
            x0, x1, y0, y1 = min(x0, px0), max(x1, px1), min(y0, py0), max(y1, py1)
        return (x0, x1, y0, y1)

    def __str__(self) -> str:
        if not self.parts:
            return "nowhere"
        if len(self.parts) == 1:
            return str(self.parts[0])
        return " | ".join(p._wrapped() for p in self.parts)

    def _wrapped(self) -> str:
        if len(self.parts) == 1:
            return self.parts[0]._wrapped()
        return f"({self})" if self.parts else str(self)


@dataclass(frozen=True, slots=True)
class Intersection(Region):
    """The points in all of the parts (the empty intersection is EVERYWHERE)."""

    parts: tuple[Region, ...]

    def contains(self, x: float, y: float) -> bool:
        for p in self.parts:
            if not p.contains(x, y):
                return False
        return True

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        for p in self.parts:
            p.collect_params(ax, ay, bx, by, out)

    def bounds(self) -> Bounds:
        x0, x1, y0, y1 = _PLANE
        for p in self.parts:
            px0, px1, py0, py1 = p.bounds()
            x0, x1, y0, y1 = max(x0, px0), min(x1, px1), max(y0, py0), min(y1, py1)
        return (x0, x1, y0, y1)

    def __str__(self) -> str:
        if not self.parts:
            return "everywhere"
        if len(self.parts) == 1:
            return str(self.parts[0])
        return " & ".join(p._wrapped() for p in self.parts)

    def _wrapped(self) -> str:
        if len(self.parts) == 1:
            return self.parts[0]._wrapped()
        return f"({self})" if self.parts else str(self)


@dataclass(frozen=True, slots=True)
class Complement(Region):
    """The points not in `inner`."""

    inner: Region

    def contains(self, x: float, y: float) -> bool:
        return not self.inner.contains(x, y)

    def collect_params(self, ax: float, ay: float, bx: float, by: float, out: list[float]) -> None:
        self.inner.collect_params(ax, ay, bx, by, out)

    def bounds(self) -> Bounds:
        return _PLANE

    def __invert__(self) -> Region:
        return self.inner

    def __str__(self) -> str:
        return f"~{self.inner._wrapped()}"


EVERYWHERE: Region = Intersection(())
NOWHERE: Region = Union(())


@dataclass(frozen=True, slots=True)
class Crossing:
    """The path enters (entering=True) or leaves the region named `region` at arc length `s`
    (metres from the path's start), at the point (x, y)."""

    s: float
    x: float
    y: float
    region: str
    entering: bool


def _points(path: Sequence[tuple[float, float]]) -> list[tuple[float, float]]:
    pts = [(float(x), float(y)) for x, y in path]
    if not pts:
        raise ValueError("a path needs at least one point")
    return pts


def arc_lengths(path: Sequence[tuple[float, float]]) -> list[float]:
    """The cumulative arc length at each point of the path; starts with 0.0."""
    pts = _points(path)
    out = [0.0]
    s = 0.0
    px, py = pts[0]
    for x, y in pts[1:]:
        s += math.hypot(x - px, y - py)
        out.append(s)
        px, py = x, y
    return out


def point_at(path: Sequence[tuple[float, float]], s: float) -> tuple[float, float]:
    """The point at arc length s along the path, s clamped to [0, length]."""
    pts = _points(path)
    cum = arc_lengths(pts)
    if not s > 0.0:
        return pts[0]
    if s >= cum[-1]:
        return pts[-1]
    k = bisect_right(cum, s) - 1  # cum[k] <= s < cum[k + 1]: never a zero-length segment
    (ax, ay), (bx, by) = pts[k], pts[k + 1]
    t = (s - cum[k]) / (cum[k + 1] - cum[k])
    return (ax + t * (bx - ax), ay + t * (by - ay))


def inside_at_start(path: Sequence[tuple[float, float]], regions: Mapping[str, Region]) -> dict[str, bool]:
    """For every named region, whether the path's first point is in it."""
    x, y = _points(path)[0]
    return {name: region.contains(x, y) for name, region in regions.items()}


_Segment = tuple[float, float, float, float, float, float, float, float, float, float, float, float]


def _segments(pts: list[tuple[float, float]]) -> list[_Segment]:
    """(ax, ay, bx, by, dx, dy, length, s at a, xmin, xmax, ymin, ymax) of each segment of
    nonzero length."""
    segs: list[_Segment] = []
    s = 0.0
    ax, ay = pts[0]
    for bx, by in pts[1:]:
        dx = bx - ax
        dy = by - ay
        length = math.hypot(dx, dy)
        if length > 0.0:
            segs.append(
                (ax, ay, bx, by, dx, dy, length, s, min(ax, bx), max(ax, bx), min(ay, by), max(ay, by))
            )
            s += length
        ax, ay = bx, by
    return segs


_BOUNDS: dict[int, tuple[Region, Bounds]] = {}


def _bounds(region: Region) -> Bounds:
    """`region.bounds()`, kept per region object: regions are immutable, and a composite one
    (the doorway discs of a whole wing) computes its box from all its parts at every call."""
    found = _BOUNDS.get(id(region))
    if found is not None and found[0] is region:
        return found[1]
    box = region.bounds()
    if len(_BOUNDS) >= 1024:
        _BOUNDS.clear()
    _BOUNDS[id(region)] = (region, box)  # (the region is held: its id is not reused meanwhile)
    return box


def _region_crossings(
    name: str, region: Region, start: tuple[float, float], segs: list[_Segment]
) -> list[Crossing]:
    rx0, rx1, ry0, ry1 = _bounds(region)
    state = region.contains(*start)
    found: list[Crossing] = []
    params: list[float] = []
    cuts: list[float] = []
    for ax, ay, bx, by, dx, dy, length, s0, sx0, sx1, sy0, sy1 in segs:
        if sx1 < rx0 or sx0 > rx1 or sy1 < ry0 or sy0 > ry1:
            # The segment misses the region's closed bounding box: outside all along.
            if state:
                found.append(Crossing(s0, ax, ay, name, False))
                state = False
            continue
        params.clear()
        region.collect_params(ax, ay, bx, by, params)
        cuts.clear()
        if params:
            tol = EPS / length
            hi = 1.0 - tol
            last = 0.0
            params.sort()
            for u in params:
                if u - last > tol and u < hi:
                    cuts.append(u)
                    last = u
        cuts.append(1.0)
        prev = 0.0
        for u in cuts:
            um = 0.5 * (prev + u)
            inside = region.contains(ax + um * dx, ay + um * dy)
            if inside != state:
                if prev == 0.0:
                    found.append(Crossing(s0, ax, ay, name, inside))
                else:
                    found.append(Crossing(s0 + prev * length, ax + prev * dx, ay + prev * dy, name, inside))
                state = inside
            prev = u
    # Crossings alternate (each flips the state); a pair closer than EPS is rounding: cancel it.
    merged: list[Crossing] = []
    for c in found:
        if merged and c.s - merged[-1].s < EPS:
            merged.pop()
        else:
            merged.append(c)
    return merged


_BY_S_THEN_NAME = attrgetter("s", "region")


def crossings(path: Sequence[tuple[float, float]], regions: Mapping[str, Region]) -> list[Crossing]:
    """Where the polyline `path` (at least one point) enters and leaves each named region, in
    increasing arc length, ties broken by region name.

    Membership at the first point is the initial state (see `inside_at_start`): a region the
    path starts in yields no crossing at s=0, one it is entered and left again yields two. (A
    first point lying exactly on a boundary may differ from the points just after it: that
    change is a crossing at s=0.) Tangent touches yield nothing; a vertex exactly on a boundary
    yields one crossing if the path goes through, none if it turns back; zero-length segments
    are ignored."""
    pts = _points(path)
    segs = _segments(pts)
    if not segs:
        return []
    out: list[Crossing] = []
    for name, region in regions.items():
        out.extend(_region_crossings(name, region, pts[0], segs))
    out.sort(key=_BY_S_THEN_NAME)
    return out
