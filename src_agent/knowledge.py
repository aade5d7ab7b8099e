"""What the controller knows of its environment: the SATD map as the map server serves it.

Static knowledge (rooms, doors, furniture, approach poses, places, people) comes from the map
server's latched map description; dynamic beliefs (door states, the robot's pose) come from
fluents. The same object serves execution (built from the bus) and projection (built from the
map file), so plans and the scheduler never touch the map file or the world directly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

HALLWAY_Y = (8.17, 13.10)


@dataclass(frozen=True)
class Place:
    name: str
    x: float
    y: float
    theta: float  # rad
    room: str  # room name or "hallway"


class MapKnowledge:
    def __init__(self, description: dict[str, Any]) -> None:
        self.name = description["name"]
        self.rooms: dict[str, dict[str, Any]] = {}
        self.places: dict[str, Place] = {}
        self.people: dict[str, dict[str, Any]] = {}
        self.objects = list(description["objects"])
        for o in self.objects:
            if o["category"] == "room":
                self.rooms[o["name"]] = o
            elif o["category"] == "person":
                self.people[o["name"]] = o
            elif "approach" in o:
                x, y, th = o["approach"]
                self.places[o["name"]] = Place(o["name"], x, y, math.radians(th), o["room"])
            elif o["category"] == "place":
                x, y, th = o["pose"]
                self.places[o["name"]] = Place(o["name"], x, y, math.radians(th), o["room"] or "hallway")
        self.doors: dict[str, dict[str, Any]] = {d["name"]: d for d in description["doors"]}
        self._costs: dict[tuple[tuple[float, float, str], tuple[float, float, str]], float] = {}
        self.regions = {r["name"]: r for r in description["regions"]}
        for name, door in self.doors.items():
            hx, hy = door["hinge"]
            cx = hx + door["width"] / 2
            out = 1.2 if door["side"] == "south" else -1.2
            self.places[f"door-{name}"] = Place(
                f"door-{name}", cx, hy + out, -math.pi / 2 if out > 0 else math.pi / 2, "hallway"
            )

    @classmethod
    def from_map_file(cls, name: str = "a-wing") -> MapKnowledge:
        """For projection and tests: the same description the map server would serve."""
        from maps.satd import SatdMap

        return cls(SatdMap.load(name).to_dict())

    @property
    def hallway_y(self) -> tuple[float, float]:
        """The y range of the hallway's interior (the A-wing's is HALLWAY_Y, Fig. 2.11; the
        museum's exhibition hall is most of the building)."""
        for r in self.regions.values():
            if r["kind"] == "hallway":
                return (float(r["rect"][1]), float(r["rect"][3]))
        return HALLWAY_Y

    def place(self, name: str) -> Place:
        if name in self.places:
            return self.places[name]
        if name in self.people:
            return self.places[self.people[name]["desk"]]
        raise KeyError(f"unknown place {name!r}")

    def room_of_place(self, name: str) -> str:
        return self.place(name).room

    def door_centre_x(self, room: str) -> float:
        d = self.doors[room]
        return d["hinge"][0] + d["width"] / 2

    def room_at(self, x: float, y: float) -> str | None:
        for kind in ("doorway", "room", "hallway"):
            for r in self.regions.values():
                x0, y0, x1, y1 = r["rect"]
                if r["kind"] == kind and x0 <= x <= x1 and y0 <= y <= y1:
                    return r["name"].removeprefix("doorway-") if kind == "doorway" else r["name"]
        return None

    def travel_cost(self, a: tuple[float, float, str], b: tuple[float, float, str]) -> float:
        """Approximate path length between two points in rooms (through their doorways); kept,
        since a scheduler (and every projection of it) asks for the same pairs again and again."""
        key = (a, b)
        cost = self._costs.get(key)
        if cost is None:
            cost = self._costs[key] = self._travel_cost(a, b)
        return cost

    def _travel_cost(self, a: tuple[float, float, str], b: tuple[float, float, str]) -> float:
        (ax, ay, ar), (bx, by, br) = a, b
        if ar == br:
            return math.hypot(ax - bx, ay - by)
        total, px, py = 0.0, ax, ay
        for room in (ar, br):
            if room in self.doors:
                cx = self.door_centre_x(room)
                hy = sum(HALLWAY_Y) / 2
                if room == ar:
                    total += math.hypot(px - cx, py - hy)
                    px, py = cx, hy
        if br in self.doors:
            cx = self.door_centre_x(br)
            total += abs(px - cx) + math.hypot(cx - bx, sum(HALLWAY_Y) / 2 - by)
        else:
            total += math.hypot(px - bx, py - by)
        return total
