"""Items (letters, books) and where they are: on a piece of furniture or in the robot's container.

The ground truth the run result reports (`items`), and positions for the camera renderer:
items on a table top are spread along its front edge so that several stay distinguishable.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from maps.satd import SatdMap
from world.scenario import ItemSetup

ROBOT = "robot"
ITEM_SPACING = 0.25  # m between items on the same furniture
FRONT_INSET = 0.15  # m from the front edge of the top


@dataclass
class Item:
    id: str
    kind: str
    color: str
    at: str  # furniture name or "robot"


class Items:
    def __init__(self, satd: SatdMap, setups: tuple[ItemSetup, ...]) -> None:
        self.satd = satd
        self.items: dict[str, Item] = {s.id: Item(s.id, s.kind, s.color, s.at) for s in setups}

    def locations(self) -> dict[str, str]:
        return {i.id: i.at for i in self.items.values()}

    def move(self, item_id: str, to: str) -> bool:
        """Put an item somewhere else; False when it is already there."""
        if to != ROBOT and to not in self.satd.furniture:
            raise KeyError(f"unknown furniture {to!r}")
        item = self.items[item_id]
        if item.at == to:
            return False
        item.at = to
        return True

    def on(self, place: str) -> list[Item]:
        return sorted((i for i in self.items.values() if i.at == place), key=lambda i: i.id)

    def positions(self) -> list[tuple[Item, float, float, float]]:
        """(item, x, y, z) of every item lying on furniture (items in the container are not shown)."""
        out = []
        for name in sorted({i.at for i in self.items.values() if i.at != ROBOT}):
            f = self.satd.furniture[name]
            cx, cy, th = f.pose
            w, d, h = f.size
            fx, fy, lx, ly = math.cos(th), math.sin(th), -math.sin(th), math.cos(th)
            here = self.on(name)
            forward = max(d / 2 - FRONT_INSET, 0.0)
            z = h if f.category in ("desk", "table") else min(h, 1.0)
            for k, item in enumerate(here):
                lateral = (k - (len(here) - 1) / 2) * ITEM_SPACING
                lateral = max(-w / 2 + 0.1, min(w / 2 - 0.1, lateral))
                out.append((item, cx + forward * fx + lateral * lx, cy + forward * fy + lateral * ly, z))
        return out
