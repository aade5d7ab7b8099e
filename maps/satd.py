"""The SATD map: symbolic objects with category, geometry and attributes (book §2.2).

One file (`maps/<name>.yaml`) describes the environment; this module turns it into

* symbolic objects (rooms, doorways, doors, furniture, places, people, exhibits) with
  attributes that the map server's queries and the language server's reference resolution use,
* geometry: wall and furniture boxes with a height range, door leaves, regions, so that the
  world (pymunk), the sensors' ray caster, the occupancy grids and the camera renderer all
  derive from the same numbers.

Units are metres and radians inside the code; the file uses degrees for headings.
It imports no zenoh: the map server process is a thin wrapper around `SatdMap`.

A museum map (book §6.2, MINERVA; `maps/museum.yaml`) adds two optional sections: `exhibits`
(each stands on a plinth, an obstacle box of its own, and has a presentation pose the robot
presents it from) and `tour_pairs` (the unordered exhibit pairs that fit together topic-wise: a
tour may go from one to the other). Maps without them (the A-wing) have no exhibits and no pairs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

MAP_DIR = Path(__file__).resolve().parent

LASER_HEIGHT = 0.25  # the B21's lasers are mounted low: they see table legs only
SONAR_HEIGHT = 0.85  # the sonar ring; its wide cones reach down to table tops
TABLE_HEIGHT = 0.73  # the height at which table and desk tops are obstacles
LEG_SIZE = 0.05
# A rope barrier (category `barrier`) is only its rope: a band this deep below its height. At
# 0.8..0.95 m it is above the low lasers and inside the sonar cones; its posts are left out (thin,
# and at the ends, where the robot does not go). Minerva's problem: obstacles the lasers miss.
ROPE_BAND = 0.15
EXHIBIT_SIZE = (0.8, 0.8, 1.2)  # a plinth's default extent along x, along y, and height (m)
PRESENTATION_FACING = math.radians(30.0)  # a presentation pose must face its exhibit this closely


class MapError(ValueError):
    """A map file that cannot be used, with the offending entry named."""


def resolve_place(satd: SatdMap, name: Any) -> tuple[float, float, float]:
    """`satd.resolve_pose(name)` for a name that arrived in a request (any value): MapError (a
    ValueError) for anything that is not a name of the map."""
    if not isinstance(name, str) or not name or len(name) > 200:
        raise MapError(f"place must be a name of map {satd.name} (a string), not {name!r:.40}")
    return satd.resolve_pose(name)


def known_maps() -> list[str]:
    """The names of the maps in the maps folder (`maps/<name>.yaml`), sorted."""
    return sorted(p.stem for p in MAP_DIR.glob("*.yaml"))


@dataclass(frozen=True)
class Box:
    """An axis-aligned obstacle box with a vertical extent (z0..z1) and a surface kind."""

    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    z1: float
    kind: str  # wall | table-top | leg | shelf | wastebasket | pillar | barrier | exhibit | ...
    owner: str = ""  # the furniture or wall it belongs to

    def seen_at(self, z: float) -> bool:
        return self.z0 <= z <= self.z1


@dataclass(frozen=True)
class Region:
    """A named rectangle: a room interior, the hallway or a doorway."""

    name: str
    kind: str  # room | hallway | doorway
    x0: float
    y0: float
    x1: float
    y1: float

    def contains(self, x: float, y: float) -> bool:
        return self.x0 <= x <= self.x1 and self.y0 <= y <= self.y1

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2, (self.y0 + self.y1) / 2)


@dataclass(frozen=True)
class Door:
    """A hinged door leaf in a doorway of the hallway wall; it swings into its room.

    Angle 0 is closed (the leaf lies in the wall line towards the east jamb), pi/2 fully open.
    """

    name: str  # the room's name: doors are called after the room they lead into
    room: str
    side: str  # south | north
    hinge: tuple[float, float]
    width: float
    p_open: float
    doorway: Region

    def leaf_end(self, angle: float) -> tuple[float, float]:
        """End point of the leaf at opening `angle` (radians)."""
        phi = -angle if self.side == "south" else angle
        return (self.hinge[0] + self.width * math.cos(phi), self.hinge[1] + self.width * math.sin(phi))

    @property
    def centre(self) -> tuple[float, float]:
        return self.doorway.centre

    def hallway_side(self, offset: float = 0.8) -> tuple[float, float]:
        """A point in the hallway in front of the doorway."""
        cx, cy = self.centre
        return (cx, cy + offset if self.side == "south" else cy - offset)


@dataclass(frozen=True)
class Furniture:
    name: str
    category: str
    room: str
    pose: tuple[float, float, float]  # x, y, front heading (rad)
    size: tuple[float, float, float]  # width along the front, depth, height
    owner: str | None = None
    attributes: dict[str, Any] = field(default_factory=dict)
    movable: bool = False

    def footprint(self) -> tuple[float, float, float, float]:
        """Axis-aligned footprint (front headings are multiples of 90 degrees)."""
        x, y, th = self.pose
        w, d, _ = self.size
        along_x = abs(math.cos(th)) > 0.5  # depth runs along x when the front faces east/west
        hx, hy = (d / 2, w / 2) if along_x else (w / 2, d / 2)
        return (x - hx, y - hy, x + hx, y + hy)

    def approach_pose(self, distance: float) -> tuple[float, float, float]:
        """The pose `distance` in front of the furniture, facing it."""
        x, y, th = self.pose
        reach = self.size[1] / 2 + distance
        return (x + reach * math.cos(th), y + reach * math.sin(th), _wrap(th + math.pi))

    def boxes(self) -> list[Box]:
        x0, y0, x1, y1 = self.footprint()
        h = self.size[2]
        if self.category in ("desk", "table"):
            top = Box(x0, y0, x1, y1, h - 0.04, h, "table-top", self.name)
            s = LEG_SIZE
            legs = [
                Box(lx, ly, lx + s, ly + s, 0.0, h - 0.04, "leg", self.name)
                for lx in (x0 + 0.03, x1 - 0.03 - s)
                for ly in (y0 + 0.03, y1 - 0.03 - s)
            ]
            return [top, *legs]
        if self.category == "barrier":
            return [Box(x0, y0, x1, y1, h - ROPE_BAND, h, "barrier", self.name)]
        return [Box(x0, y0, x1, y1, 0.0, h, self.category, self.name)]


@dataclass(frozen=True)
class Place:
    name: str
    pose: tuple[float, float, float]
    role: str = ""


@dataclass(frozen=True)
class Exhibit:
    """A museum exhibit (book §6.2): what a tour presents.

    `pose` is the exhibit's own position (x, y): the centre of the plinth it stands on, an
    axis-aligned obstacle box of `size` (extent along x, along y, height) that the world, the
    sensors and the planners see like furniture. `presentation` is the pose (x, y, heading) the
    robot presents from, facing the exhibit; `talk_s` the length of its oral presentation (s).
    """

    name: str
    topic: str
    pose: tuple[float, float]
    presentation: tuple[float, float, float]
    talk_s: float
    size: tuple[float, float, float] = EXHIBIT_SIZE

    def footprint(self) -> tuple[float, float, float, float]:
        x, y = self.pose
        hx, hy = self.size[0] / 2, self.size[1] / 2
        return (x - hx, y - hy, x + hx, y + hy)

    def box(self) -> Box:
        x0, y0, x1, y1 = self.footprint()
        return Box(x0, y0, x1, y1, 0.0, self.size[2], "exhibit", self.name)


@dataclass(frozen=True)
class Person:
    name: str
    desk: str
    mail: str


@dataclass(frozen=True)
class Room:
    name: str
    side: str
    role: str
    p_open: float
    occupants: tuple[str, ...]
    region: Region


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _pose(raw: Any, where: str) -> tuple[float, float, float]:
    if not (
        isinstance(raw, (list, tuple)) and len(raw) == 3 and all(isinstance(v, (int, float)) for v in raw)
    ):
        raise MapError(f"{where}: pose must be [x, y, heading_deg], got {raw!r}")
    return (float(raw[0]), float(raw[1]), math.radians(float(raw[2])))


def _size(raw: Any, where: str) -> tuple[float, float, float]:
    if not (isinstance(raw, (list, tuple)) and len(raw) == 3):
        raise MapError(f"{where}: size must be three numbers, got {raw!r}")
    return (float(raw[0]), float(raw[1]), float(raw[2]))


class SatdMap:
    """The environment map: symbolic objects plus derived geometry."""

    def __init__(self, data: dict[str, Any], source: str = "<map>") -> None:
        try:
            self._build(data)
        except (KeyError, TypeError, IndexError) as exc:
            raise MapError(f"{source}: malformed map ({exc!r})") from exc
        self.source = source

    # ---------------------------------------------------------------- loading
    @classmethod
    def load(cls, name_or_path: str | Path = "a-wing") -> SatdMap:
        path = Path(name_or_path)
        if not path.suffix:
            path = MAP_DIR / f"{name_or_path}.yaml"
        if not path.exists():
            raise MapError(
                f"map {name_or_path!r} not found (looked for {path.name} in the maps folder;"
                f" known maps: {', '.join(known_maps())})"
            )
        with open(path, encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
        return cls(data, source=path.name)

    def _build(self, d: dict[str, Any]) -> None:
        self.name: str = d["name"]
        self.bounds = tuple(float(v) for v in d["bounds"])
        self.outer_wall = float(d["outer_wall"])
        self.room_wall = float(d["room_wall"])
        self.doorway_width = float(d["doorway_width"])
        self.door_open = math.radians(float(d["door_open_deg"]))
        self.door_closed = math.radians(float(d["door_closed_deg"]))
        self.approach_distance = float(d["approach_distance"])
        self.mail_domain: str = d["mail_domain"]
        self.robot_mail: str = d["robot_mail"]
        self.robot_start = _pose(d["robot_start"]["pose"], "robot_start")
        hw = d["hallway"]
        bx0, by0, bx1, by1 = self.bounds
        t = self.outer_wall
        hy0, hy1 = hw["interior_y"]
        self.south_wall_y = tuple(hw["south_wall_y"])
        self.north_wall_y = tuple(hw["north_wall_y"])
        self.hallway = Region(hw["name"], "hallway", bx0 + t, hy0, bx1 - t, hy1)

        self.rooms: dict[str, Room] = {}
        self.doors: dict[str, Door] = {}
        for r in d["rooms"]:
            name = r["name"]
            x0, x1 = float(r["x"][0]), float(r["x"][1])
            ix0 = x0 + (t if x0 <= bx0 else self.room_wall / 2)
            ix1 = x1 - (t if x1 >= bx1 else self.room_wall / 2)
            if r["side"] == "south":
                region = Region(name, "room", ix0, by0 + t, ix1, self.south_wall_y[0])
                wy0, wy1 = self.south_wall_y
            elif r["side"] == "north":
                region = Region(name, "room", ix0, self.north_wall_y[1], ix1, by1 - t)
                wy0, wy1 = self.north_wall_y
            else:
                raise MapError(f"room {name}: side must be south or north")
            self.rooms[name] = Room(
                name, r["side"], r["role"], float(r["p_open"]), tuple(r.get("occupants", ())), region
            )
            cx = float(r["door_x"])
            half = self.doorway_width / 2
            doorway = Region(f"doorway-{name}", "doorway", cx - half, wy0, cx + half, wy1)
            self.doors[name] = Door(
                name,
                name,
                r["side"],
                (cx - half, (wy0 + wy1) / 2),
                self.doorway_width,
                float(r["p_open"]),
                doorway,
            )

        self.furniture: dict[str, Furniture] = {}
        for f in d["furniture"]:
            name = f["name"]
            if f["room"] not in self.rooms and f["room"] != self.hallway.name:  # pillars stand in the hall
                raise MapError(f"furniture {name}: unknown room {f['room']!r}")
            self.furniture[name] = Furniture(
                name,
                f["category"],
                f["room"],
                _pose(f["pose"], name),
                _size(f["size"], f"furniture {name}"),
                f.get("owner"),
                dict(f.get("attributes", {})),
                bool(f.get("movable", False)),
            )
        self.places: dict[str, Place] = {
            p["name"]: Place(p["name"], _pose(p["pose"], p["name"]), p.get("role", "")) for p in d["places"]
        }
        self.people: dict[str, Person] = {}
        for p in d["people"]:
            if p["desk"] not in self.furniture:
                raise MapError(f"person {p['name']}: unknown desk {p['desk']!r}")
            self.people[p["name"]] = Person(p["name"], p["desk"], f"{p['name']}@{self.mail_domain}")
        self.walls: list[Box] = self._derive_walls()
        self.exhibits: dict[str, Exhibit] = self._exhibits(d.get("exhibits") or [])
        self.tour_pairs: frozenset[frozenset[str]] = self._tour_pairs(d.get("tour_pairs"))

    def _exhibits(self, raw: list[dict[str, Any]]) -> dict[str, Exhibit]:
        """The exhibits, each checked: a new name, its plinth and its presentation pose inside the
        bounds and in free space, the presentation pose facing the exhibit."""
        out: dict[str, Exhibit] = {}
        taken = {**dict.fromkeys(self.rooms, "room"), **dict.fromkeys(self.furniture, "furniture")}
        taken |= {**dict.fromkeys(self.places, "place"), **dict.fromkeys(self.people, "person")}
        static = [*self.walls, *(b for f in self.furniture.values() for b in f.boxes())]
        for e in raw:
            name = str(e["name"])
            if name in out:
                raise MapError(f"exhibit {name}: duplicate exhibit name")
            if name in taken:
                raise MapError(f"exhibit {name}: the name is already a {taken[name]}'s")
            topic, talk = e["topic"], e["talk_s"]
            if not (isinstance(topic, str) and topic):
                raise MapError(f"exhibit {name}: topic must be a word, got {topic!r}")
            if not (isinstance(talk, (int, float)) and math.isfinite(talk) and talk > 0):
                raise MapError(f"exhibit {name}: talk_s must be a positive number of seconds, got {talk!r}")
            pos = e["pose"]
            if not (
                isinstance(pos, (list, tuple))
                and len(pos) == 2
                and all(isinstance(v, (int, float)) for v in pos)
            ):
                raise MapError(f"exhibit {name}: pose must be the exhibit's position [x, y], got {pos!r}")
            size = _size(e.get("size", EXHIBIT_SIZE), f"exhibit {name}")
            if min(size) <= 0:
                raise MapError(f"exhibit {name}: size must be three positive extents [x, y, height]")
            ex = Exhibit(
                name,
                topic,
                (float(pos[0]), float(pos[1])),
                _pose(e["presentation"], f"exhibit {name} presentation"),
                float(talk),
                size,
            )
            others = [*static, *(o.box() for o in out.values())]
            self._check_free(f"exhibit {name}: its position", ex.pose, others)
            px, py, pth = ex.presentation
            self._check_free(f"exhibit {name}: its presentation pose", (px, py), [*others, ex.box()])
            off = _wrap(math.atan2(ex.pose[1] - py, ex.pose[0] - px) - pth)
            if abs(off) > PRESENTATION_FACING:
                raise MapError(
                    f"exhibit {name}: the presentation pose does not face the exhibit "
                    f"({math.degrees(off):+.0f} degrees off)"
                )
            out[name] = ex
        return out

    def _check_free(self, what: str, xy: tuple[float, float], boxes: Iterable[Box]) -> None:
        x, y = xy
        bx0, by0, bx1, by1 = self.bounds
        if not (bx0 < x < bx1 and by0 < y < by1):
            raise MapError(f"{what} ({x:g}, {y:g}) lies outside the map bounds {list(self.bounds)}")
        for b in boxes:
            if b.x0 <= x <= b.x1 and b.y0 <= y <= b.y1:
                raise MapError(f"{what} ({x:g}, {y:g}) lies inside {b.kind} {b.owner}")

    def _tour_pairs(self, raw: list[Any] | None) -> frozenset[frozenset[str]]:
        """The unordered pairs of exhibits that fit together topic-wise (book §6.2.2). When the
        section is there, every exhibit must be in a pair (one in none could never be toured)."""
        if raw is None:
            return frozenset()
        pairs: set[frozenset[str]] = set()
        for entry in raw:
            if not (isinstance(entry, (list, tuple)) and len(entry) == 2):
                raise MapError(f"tour pair {entry!r}: must be two exhibit names")
            for name in entry:
                if name not in self.exhibits:
                    raise MapError(f"tour pair {list(entry)}: unknown exhibit {name!r}")
            if entry[0] == entry[1]:
                raise MapError(f"tour pair {list(entry)}: an exhibit does not pair with itself")
            pair = frozenset(entry)
            if pair in pairs:
                raise MapError(f"tour pair {list(entry)}: duplicate (pairs are unordered)")
            pairs.add(pair)
        lonely = [name for name in self.exhibits if not any(name in p for p in pairs)]
        if lonely:
            raise MapError(f"tour_pairs: exhibit(s) in no pair: {', '.join(lonely)}")
        return frozenset(pairs)

    def _derive_walls(self) -> list[Box]:
        bx0, by0, bx1, by1 = self.bounds
        t, H = self.outer_wall, 3.0
        walls = [
            Box(bx0, by0, bx1, by0 + t, 0, H, "wall", "outer-south"),
            Box(bx0, by1 - t, bx1, by1, 0, H, "wall", "outer-north"),
            Box(bx0, by0, bx0 + t, by1, 0, H, "wall", "outer-west"),
            Box(bx1 - t, by0, bx1, by1, 0, H, "wall", "outer-east"),
        ]
        for side, (wy0, wy1) in (("south", self.south_wall_y), ("north", self.north_wall_y)):
            gaps = sorted((d.doorway.x0, d.doorway.x1) for d in self.doors.values() if d.side == side)
            x = bx0
            for g0, g1 in gaps:
                walls.append(Box(x, wy0, g0, wy1, 0, H, "wall", f"hallway-{side}"))
                x = g1
            walls.append(Box(x, wy0, bx1, wy1, 0, H, "wall", f"hallway-{side}"))
            seps = sorted(
                {r.region.x1 + self.room_wall / 2 for r in self.rooms.values() if r.side == side} - {bx1}
            )
            ry0, ry1 = (by0, wy0) if side == "south" else (wy1, by1)
            half = self.room_wall / 2
            walls += [
                Box(sx - half, ry0, sx + half, ry1, 0, H, "wall", f"room-wall-{side}")
                for sx in seps
                if sx < bx1 - t
            ]
        return walls

    # ---------------------------------------------------------------- geometry
    def boxes(self) -> list[Box]:
        """Every static obstacle box: walls, furniture and exhibit plinths (doors are separate: they
        move)."""
        out = list(self.walls)
        for f in self.furniture.values():
            out += f.boxes()
        out += [e.box() for e in self.exhibits.values()]
        return out

    def regions(self) -> list[Region]:
        return (
            [d.doorway for d in self.doors.values()]
            + [r.region for r in self.rooms.values()]
            + [self.hallway]
        )

    def region_at(self, x: float, y: float) -> Region | None:
        """The region (doorway first, then room, then hallway) that contains the point."""
        for reg in self.regions():
            if reg.contains(x, y):
                return reg
        return None

    def room_of(self, x: float, y: float) -> str | None:
        reg = self.region_at(x, y)
        if reg is None:
            return None
        return reg.name.removeprefix("doorway-") if reg.kind == "doorway" else reg.name

    def door_state(self, angle: float) -> str:
        if angle > self.door_open:
            return "open"
        if angle < self.door_closed:
            return "closed"
        return "ajar"

    def resolve_pose(self, name: str) -> tuple[float, float, float]:
        """A pose for a room, furniture (its approach pose), place, exhibit (its presentation pose:
        navigation targets an exhibit by name), person or door name."""
        if name in self.furniture:
            return self.furniture[name].approach_pose(self.approach_distance)
        if name in self.places:
            return self.places[name].pose
        if name in self.exhibits:
            return self.exhibits[name].presentation
        if name in self.people:
            return self.resolve_pose(self.people[name].desk)
        if name in self.rooms:
            cx, cy = self.rooms[name].region.centre
            return (cx, cy, math.pi / 2 if self.rooms[name].side == "south" else -math.pi / 2)
        kinds = (
            "room, furniture, place, exhibit or person"
            if self.exhibits
            else "room, furniture, place or person"
        )
        raise MapError(f"unknown place {name!r} (not a {kinds} of map {self.name})")

    def occupancy_grid(
        self,
        height: float = LASER_HEIGHT,
        resolution: float = 0.1,
        door_angles: dict[str, float] | None = None,
    ) -> np.ndarray:
        """Boolean grid (rows = y, cols = x) of cells occupied at `height`.

        Doors are drawn only when `door_angles` gives their angle (they are dynamic; planners
        add them from their beliefs).
        """
        bx0, by0, bx1, by1 = self.bounds
        ny, nx = int(math.ceil((by1 - by0) / resolution)), int(math.ceil((bx1 - bx0) / resolution))
        grid = np.zeros((ny, nx), dtype=bool)

        def fill(x0: float, y0: float, x1: float, y1: float) -> None:
            c0, c1 = int(math.floor((x0 - bx0) / resolution)), int(math.ceil((x1 - bx0) / resolution))
            r0, r1 = int(math.floor((y0 - by0) / resolution)), int(math.ceil((y1 - by0) / resolution))
            grid[max(r0, 0) : max(r1, 0), max(c0, 0) : max(c1, 0)] = True

        for b in self.boxes():
            if b.seen_at(height):
                fill(b.x0, b.y0, b.x1, b.y1)
        for name, angle in (door_angles or {}).items():
            door = self.doors[name]
            ex, ey = door.leaf_end(angle)
            hx, hy = door.hinge
            for s in np.linspace(0.0, 1.0, int(door.width / (resolution / 2)) + 1):
                px, py = hx + s * (ex - hx), hy + s * (ey - hy)
                fill(px - 0.03, py - 0.03, px + 0.03, py + 0.03)
        return grid

    # ---------------------------------------------------------------- symbolic
    def objects(self) -> Iterable[dict[str, Any]]:
        """Every symbolic object as a flat attribute dict (what queries select from)."""
        for r in self.rooms.values():
            yield {
                "name": r.name,
                "category": "room",
                "room": r.name,
                "role": r.role,
                "side": r.side,
                "occupants": list(r.occupants),
                "p_open": r.p_open,
            }
        for d in self.doors.values():
            yield {"name": f"door-{d.name}", "category": "door", "room": d.room, "p_open": d.p_open}
        for f in self.furniture.values():
            ax, ay, ath = f.approach_pose(self.approach_distance)
            yield {
                "name": f.name,
                "category": f.category,
                "room": f.room,
                "owner": f.owner,
                "pose": [f.pose[0], f.pose[1], math.degrees(f.pose[2])],
                "approach": [round(ax, 3), round(ay, 3), round(math.degrees(ath), 1)],
                **f.attributes,
            }
        for p in self.places.values():
            yield {
                "name": p.name,
                "category": "place",
                "room": self.room_of(p.pose[0], p.pose[1]),
                "role": p.role,
                "pose": [p.pose[0], p.pose[1], math.degrees(p.pose[2])],
            }
        for e in self.exhibits.values():
            px, py, pth = e.presentation
            yield {
                "name": e.name,
                "category": "exhibit",
                "room": self.room_of(*e.pose),
                "topic": e.topic,
                "talk_s": e.talk_s,
                "pose": [e.pose[0], e.pose[1], 0.0],
                "approach": [px, py, round(math.degrees(pth), 1)],
            }
        for person in self.people.values():
            yield {
                "name": person.name,
                "category": "person",
                "room": self.furniture[person.desk].room,
                "desk": person.desk,
                "mail": person.mail,
            }

    def to_dict(self) -> dict[str, Any]:
        """A compact description for clients that draw or reason about the map."""
        return {
            "name": self.name,
            "bounds": list(self.bounds),
            "walls": [[b.x0, b.y0, b.x1, b.y1] for b in self.walls],
            "regions": [
                {"name": r.name, "kind": r.kind, "rect": [r.x0, r.y0, r.x1, r.y1]} for r in self.regions()
            ],
            "doors": [
                {"name": d.name, "hinge": list(d.hinge), "width": d.width, "side": d.side, "p_open": d.p_open}
                for d in self.doors.values()
            ],
            "objects": list(self.objects()),
        }
