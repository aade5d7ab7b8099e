"""The SATD map: symbolic objects with category, geometry and attributes (book §2.2).

One file (`maps/<name>.yaml`) describes the environment; this module turns it into

* symbolic objects (rooms, doorways, doors, furniture, places, people) with attributes that
  the map server's queries and the language server's reference resolution use,
* geometry: wall and furniture boxes with a height range, door leaves, regions, so that the
  world (pymunk), the sensors' ray caster, the occupancy grids and the camera renderer all
  derive from the same numbers.

Units are metres and radians inside the code; the file uses degrees for headings.
It imports no zenoh: the map server process is a thin wrapper around `SatdMap`.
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


class MapError(ValueError):
    """A map file that cannot be used, with the offending entry named."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned obstacle box with a vertical extent (z0..z1) and a surface kind."""

    x0: float
    y0: float
    x1: float
    y1: float
    z0: float
    z1: float
    kind: str  # wall | table-top | leg | shelf | wastebasket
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
        return [Box(x0, y0, x1, y1, 0.0, h, self.category, self.name)]


@dataclass(frozen=True)
class Place:
    name: str
    pose: tuple[float, float, float]
    role: str = ""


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
            raise MapError(f"map {name_or_path!r} not found (looked for {path.name} in the maps folder)")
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
            if f["room"] not in self.rooms:
                raise MapError(f"furniture {name}: unknown room {f['room']!r}")
            self.furniture[name] = Furniture(
                name,
                f["category"],
                f["room"],
                _pose(f["pose"], name),
                tuple(float(v) for v in f["size"]),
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
        """Every static obstacle box: walls and furniture (doors are separate: they move)."""
        out = list(self.walls)
        for f in self.furniture.values():
            out += f.boxes()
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
        """A pose for a room, furniture (its approach pose), place, person or door name."""
        if name in self.furniture:
            return self.furniture[name].approach_pose(self.approach_distance)
        if name in self.places:
            return self.places[name].pose
        if name in self.people:
            return self.resolve_pose(self.people[name].desk)
        if name in self.rooms:
            cx, cy = self.rooms[name].region.centre
            return (cx, cy, math.pi / 2 if self.rooms[name].side == "south" else -math.pi / 2)
        raise MapError(f"unknown place {name!r} (not a room, furniture, place or person of map {self.name})")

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
        for p in self.people.values():
            yield {
                "name": p.name,
                "category": "person",
                "room": self.furniture[p.desk].room,
                "desk": p.desk,
                "mail": p.mail,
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
