"""The A-wing drawn into a grid of terminal cells of any size, from the map server's description.

The map is stretched over the whole grid (a terminal cell is about twice as tall as it is wide,
so a uniform scale would waste half a wide terminal): columns and rows each have their own
metres per cell. Walls are drawn along their centre lines with box-drawing characters joined
to their neighbours, so a wall is one cell thick at every size; the rooms get their names
(A-111 ...; the number alone where a room is too narrow for the whole name). The static part
(walls, names, furniture) is drawn once per size and map; each frame copies it and adds the
doors as the robot believes them, the items, the planner's route to ROBOT-GOTO's goal, the path
so far, the goal and the robot with its heading. Plain code: the widget only turns the cells
into styled segments.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from rhino_cli.console.model import ConsoleModel

ARROWS = "→↗↑↖←↙↓↘"  # heading in steps of 45°, counter-clockwise from east
N, S, E, W = 1, 2, 4, 8
WALLS = {
    0: "▪",
    N: "│",
    S: "│",
    N | S: "│",
    E: "─",
    W: "─",
    E | W: "─",
    S | E: "┌",
    S | W: "┐",
    N | E: "└",
    N | W: "┘",
    N | S | E: "├",
    N | S | W: "┤",
    S | E | W: "┬",
    N | E | W: "┴",
    N | S | E | W: "┼",
}
DOORS = {"open": ("░", "bold green"), "closed": ("█", "bold red"), "ajar": ("▒", "bold yellow")}
UNSEEN_DOOR = ("?", "dim")
WALL_STYLE = "grey62"
LABEL_STYLE = "bold cyan"
ROBOT_STYLE = "bold white on blue"
ITEM_LABELS_FROM = 4.0  # columns a metre from which items carry their names
DOOR_P_FROM = 4  # cells a door spans from which the SRC's P(open) is written in it
LEGEND = "→ robot  · path  ∙ route  ◎ goal  * item  ✓ delivered  ░ open  █ closed  ▒ ajar  ? unseen"
FURNITURE = "▪"
PLACE = "+"
ROUTE = "∙"  # the planner's path to the goal (the path so far, `·`, is drawn over it)


@dataclass(frozen=True)
class Scale:
    """Metres to cells: the map's bounds stretched over `width` × `height` cells, y up."""

    x0: float
    y0: float
    x1: float
    y1: float
    width: int
    height: int

    @classmethod
    def of(cls, bounds: list[float], width: int, height: int) -> Scale:
        x0, y0, x1, y1 = bounds
        return cls(x0, y0, x1, y1, max(1, width), max(1, height))

    @property
    def cols_per_m(self) -> float:
        return self.width / (self.x1 - self.x0)

    def col(self, x: float) -> int:
        return min(self.width - 1, max(0, int((x - self.x0) / (self.x1 - self.x0) * self.width)))

    def row(self, y: float) -> int:
        return min(self.height - 1, max(0, int((self.y1 - y) / (self.y1 - self.y0) * self.height)))

    def cell(self, x: float, y: float) -> tuple[int, int]:
        return self.row(y), self.col(x)


class Canvas:
    """A grid of characters, each with a rich style string."""

    def __init__(self, width: int, height: int) -> None:
        self.width, self.height = width, height
        self.chars = [[" "] * width for _ in range(height)]
        self.styles = [[""] * width for _ in range(height)]

    def copy(self) -> Canvas:
        out = Canvas.__new__(Canvas)
        out.width, out.height = self.width, self.height
        out.chars = [row[:] for row in self.chars]
        out.styles = [row[:] for row in self.styles]
        return out

    def put(self, r: int, c: int, ch: str, style: str = "") -> None:
        if 0 <= r < self.height and 0 <= c < self.width:
            self.chars[r][c], self.styles[r][c] = ch, style

    def write(self, r: int, c: int, text: str, style: str = "", over_blank_only: bool = False) -> None:
        """`text` from column `c`, cut at the grid's edge (and, with `over_blank_only`, at the
        first cell that is not blank: a label never runs through a wall)."""
        for i, ch in enumerate(text):
            if over_blank_only and (c + i >= self.width or self.chars[r][c + i] != " "):
                return
            self.put(r, c + i, ch, style)

    def lines(self) -> list[str]:
        return ["".join(row) for row in self.chars]

    def runs(self, r: int) -> list[tuple[str, str]]:
        """Row `r` as (text, style) runs of equal style."""
        out: list[tuple[str, str]] = []
        chars, styles = self.chars[r], self.styles[r]
        start = 0
        for c in range(1, self.width + 1):
            if c == self.width or styles[c] != styles[start]:
                out.append(("".join(chars[start:c]), styles[start]))
                start = c
        return out


def door_cells(scale: Scale, door: dict[str, Any]) -> list[tuple[int, int]]:
    """The cells of a door's leaf when closed: from its hinge along the wall it sits in (an x
    run for a door on the north or south side of the hallway, a y run otherwise)."""
    hx, hy = door["hinge"][:2]
    eps = 1e-6
    if door.get("side") in ("north", "south"):
        r = scale.row(hy)
        return [(r, c) for c in range(scale.col(hx + eps), scale.col(hx + door["width"] - eps) + 1)]
    c = scale.col(hx)
    return [(r, c) for r in range(scale.row(hy + door["width"] - eps), scale.row(hy + eps) + 1)]


def places(desc: dict[str, Any]) -> dict[str, tuple[float, float]]:
    """Where a request's `at` or `to` is: furniture and places by their pose, a person at their
    desk, a room or the hallway at its middle."""
    out = {
        r["name"]: ((r["rect"][0] + r["rect"][2]) / 2, (r["rect"][1] + r["rect"][3]) / 2)
        for r in desc["regions"]
    }
    objects = desc.get("objects", [])
    out.update({o["name"]: (o["pose"][0], o["pose"][1]) for o in objects if "pose" in o})
    out.update({o["name"]: out[o["desk"]] for o in objects if o.get("desk") in out})
    return out


def _labels(name: str, room_cells: int) -> list[str]:
    """A room's names that fit between its walls, longest first: A-111, 111."""
    return [label for label in dict.fromkeys((name, name.rsplit("-", 1)[-1])) if len(label) <= room_cells]


def background(desc: dict[str, Any], width: int, height: int) -> Canvas:
    """What does not move: walls, room names, furniture and places."""
    scale = Scale.of(desc["bounds"], width, height)
    canvas = Canvas(scale.width, scale.height)
    solid: set[tuple[int, int]] = set()
    for x0, y0, x1, y1 in desc["walls"]:
        if x1 - x0 >= y1 - y0:
            r = scale.row((y0 + y1) / 2)
            solid.update((r, c) for c in range(scale.col(x0), scale.col(x1) + 1))
        else:
            c = scale.col((x0 + x1) / 2)
            solid.update((r, c) for r in range(scale.row(y1), scale.row(y0) + 1))
    doors = {cell for d in desc["doors"] for cell in door_cells(scale, d)}
    joined = solid | doors  # a wall runs on into a door beside it
    for r, c in solid - doors:
        mask = (
            (N if (r - 1, c) in joined else 0)
            | (S if (r + 1, c) in joined else 0)
            | (E if (r, c + 1) in joined else 0)
            | (W if (r, c - 1) in joined else 0)
        )
        canvas.put(r, c, WALLS[mask], WALL_STYLE)
    for o in desc.get("objects", []):
        if "pose" in o and o.get("category") not in ("room", "door", "person"):
            r, c = scale.cell(o["pose"][0], o["pose"][1])
            if canvas.chars[r][c] == " ":  # a shelf against a wall leaves the wall
                canvas.put(r, c, PLACE if o.get("category") == "place" else FURNITURE, "grey50")
    for region in desc["regions"]:
        if region["kind"] in ("room", "hallway"):
            _name_room(canvas, scale, region)
    return canvas


def _name_room(canvas: Canvas, scale: Scale, region: dict[str, Any]) -> None:
    """The room's name in its middle, or in the row nearest the middle that has room for it
    (furniture, where the items lie, is never written over) — or its number where the whole
    name fits in no row."""
    x0, y0, x1, y1 = region["rect"]
    middle, centre = scale.cell((x0 + x1) / 2, (y0 + y1) / 2)
    rows = sorted(range(scale.row(y1) + 1, scale.row(y0)), key=lambda r: abs(r - middle))
    for label in _labels(region["name"], scale.col(x1) - scale.col(x0) - 1):
        c = centre - len(label) // 2
        for r in rows:
            if all(ch == " " for ch in canvas.chars[r][c : c + len(label)]):
                canvas.write(r, c, label, LABEL_STYLE if region["kind"] == "room" else "dim cyan")
                return


def _segment(a: tuple[int, int], b: tuple[int, int]) -> list[tuple[int, int]]:
    """The cells of a straight line from `a` to `b` (both included)."""
    n = max(abs(b[0] - a[0]), abs(b[1] - a[1]), 1)
    return [(round(a[0] + (b[0] - a[0]) * i / n), round(a[1] + (b[1] - a[1]) * i / n)) for i in range(n + 1)]


def arrow(theta: float) -> str:
    """The arrow of a heading (radians, counter-clockwise from east)."""
    return ARROWS[int(round((theta % (2 * math.pi)) / (math.pi / 4))) % 8]


class MapView:
    """Draws a model's map at any size, keeping the static part of the last size drawn."""

    def __init__(self) -> None:
        self._key: tuple[int, int, int] | None = None
        self._base = Canvas(0, 0)
        self._places: dict[str, tuple[float, float]] = {}
        self._route: tuple[Any, list[tuple[int, int]]] = (None, [])  # (route, scale) and its cells

    def draw(self, model: ConsoleModel, width: int, height: int) -> Canvas:
        """The map as the model has it now (call with the model's lock held)."""
        desc = model.map
        if desc is None:
            canvas = Canvas(max(1, width), max(1, height))
            text = "waiting for map_server ..."
            canvas.write(canvas.height // 2, max(0, (canvas.width - len(text)) // 2), text, "dim")
            return canvas
        key = (id(desc), width, height)
        if key != self._key:
            self._key, self._base, self._places = key, background(desc, width, height), places(desc)
        canvas = self._base.copy()
        scale = Scale.of(desc["bounds"], width, height)
        self._doors(canvas, scale, model, desc)
        self._items(canvas, scale, model)
        self._path(canvas, scale, model)
        if model.pose is not None:
            canvas.put(*scale.cell(model.pose.x, model.pose.y), arrow(model.pose.theta), ROBOT_STYLE)
        return canvas

    @staticmethod
    def _doors(canvas: Canvas, scale: Scale, model: ConsoleModel, desc: dict[str, Any]) -> None:
        for d in desc["doors"]:
            glyph, style = DOORS.get(model.door_state(d["name"]) or "", UNSEEN_DOOR)
            cells = door_cells(scale, d)
            for r, c in cells:
                canvas.put(r, c, glyph, style)
            p = model.door_beliefs.get(d["name"], {}).get("p_open")
            if p is not None and 0.005 < p < 0.995 and len(cells) >= DOOR_P_FROM:
                r, c = cells[(len(cells) - 2) // 2]
                canvas.write(r, c, f"{min(99, round(p * 100)):02d}", style)

    def _path(self, canvas: Canvas, scale: Scale, model: ConsoleModel) -> None:
        if self._route[0] != (model.route, scale):
            cells = [scale.cell(x, y) for x, y in model.route]
            self._route = (model.route, scale), [c for a, b in zip(cells, cells[1:]) for c in _segment(a, b)]
        for r, c in self._route[1]:
            if canvas.chars[r][c] == " ":
                canvas.put(r, c, ROUTE, "magenta")
        points = [scale.cell(x, y) for x, y in model.trail]
        if model.pose is not None:
            points.append(scale.cell(model.pose.x, model.pose.y))
        for a, b in zip(points, points[1:]):
            for r, c in _segment(a, b):
                if canvas.chars[r][c] in (" ", ROUTE):
                    canvas.put(r, c, "·", "cyan")
        if model.goal is not None:
            for x, y in model.goal.via:
                canvas.put(*scale.cell(x, y), "◦", "bold magenta")
            canvas.put(*scale.cell(model.goal.x, model.goal.y), "◎", "bold magenta")

    def _items(self, canvas: Canvas, scale: Scale, model: ConsoleModel) -> None:
        """Each request's item where the robot believes it: still at its place, or delivered
        (one on board travels with the robot)."""
        for req in model.requests:
            if req.get("status") == "pending" and not req.get("picked_up_at"):
                where, mark, style = self._places.get(req.get("at") or ""), "*", "bold yellow"
            elif req.get("status") == "delivered":
                where, mark, style = self._places.get(req.get("to") or ""), "✓", "bold green"
            else:
                continue
            if where is None:
                continue
            r, c = scale.cell(*where)
            canvas.put(r, c, mark, style)
            if scale.cols_per_m >= ITEM_LABELS_FROM:
                canvas.write(r, c + 1, req.get("item", ""), style.replace("bold ", ""), over_blank_only=True)
