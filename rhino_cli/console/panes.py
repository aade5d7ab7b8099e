"""The text of the console's panes, made from a `ConsoleModel`; plain (rich text, no textual).

Each function fits its pane's size where the content allows: the module list picks the richest
row format (state, restarts, loop lag, pid) that fits the pane and goes to two or more columns
when it is wide; the fluents pack into as many columns as fit. Plans and task trees become
`Outline`s (their indentation is their nesting) for the foldable trees of the screen.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from typing import Any

from rich.text import Text

from rhino_cli.console.model import ConsoleModel, Event

FLUENTS = (
    "ROBOT-X",
    "ROBOT-Y",
    "ROBOT-O",
    "NR-OF-REMAINING-DESTS",
    "POS-AMBIGUITY",
    "BATTERY-LEVEL",
    "IN-HALLWAY?",
    "IN-DOORWAY?",
    "POS-ACCURACY",
    "LOST?",
)
MARKS = {
    "up": ("●", "green"),
    "down": ("✗", "red"),
    "restarting": ("↻", "yellow"),
    "hung": ("z", "red"),
    "failed": ("!", "bold red"),
    "running": ("●", "dim green"),  # the heartbeat's word, of a program the HLI does not watch
    "degraded": ("●", "yellow"),
}
MODULES_TITLE = "modules  ● up ✗ down ↻ restarting z hung ! failed"
STATUS_STYLES = {
    "running": "bold yellow",
    "succeeded": "green",
    "failed": "bold red",
    "evaporated": "dim",
    "cancelled": "dim",
    "pending": "yellow",
    "delivered": "green",
    "rejected": "red",
}
EVENT_STYLES = {
    "failure": "bold red",
    "deliver": "bold green",
    "pickup": "green",
    "request-received": "cyan",
    "plan-adaptation": "magenta",
    "console": "bold blue",
}
VALUE_W = 6  # characters a fluent's value takes at least: the columns stay put as the values change
NAME_W, SHORT_NAME_W = 14, 11  # characters of a module's name shown (active_localiz, active_loca)
ACTIVE = "ACTIVE-PRIMARIES"  # the part of the plan that is the robot's jobs: open from the start


# ------------------------------------------------------------------ modules
def _module_cell(name: str, info: dict[str, Any], beat: Any, fields: int, name_w: int) -> Text:
    mark, style = MARKS.get(info.get("state", ""), ("?", "dim"))
    cell = Text.assemble((mark, style), " ", name[:name_w].ljust(name_w))
    if fields >= 3:
        cell.append(f" {info.get('state', '?')[:10]:<10}", style)
    cell.append(f" {info.get('restarts', 0):>2}")
    if fields >= 2:
        cell.append(f" {beat.lag * 1000:>5.1f}ms" if beat is not None else "      -", "dim")
    if fields >= 3:
        cell.append(f" {beat.pid if beat is not None else '-':>7}", "dim")
    return cell


def _state(model: ConsoleModel, name: str) -> dict[str, Any]:
    """The HLI's state of a module, or the heartbeat's of a program it does not watch (the
    world, the mail stub, the HLI itself)."""
    beat = model.beats.get(name)
    return model.modules.get(name) or {"state": beat.state if beat is not None else "?", "restarts": 0}


def modules_text(model: ConsoleModel, width: int, height: int) -> Text:
    """Every module: HLI state, restarts, loop lag of its last heartbeat and pid — as many of
    these as fit, in as many columns as the width allows (the pane scrolls when they do not)."""
    names = sorted(set(model.modules) | set(model.beats))
    if not names:
        return Text("waiting for the HLI ...", style="dim")
    longest = max(len(n) for n in names)
    cells: list[Text] = []
    for fields, name_w in ((3, NAME_W), (2, NAME_W), (1, NAME_W), (1, SHORT_NAME_W)):
        cells = [
            _module_cell(n, _state(model, n), model.beats.get(n), fields, min(name_w, longest)) for n in names
        ]
        cols = max(1, (width + 2) // (cells[0].cell_len + 2))
        if math.ceil(len(cells) / cols) <= max(1, height):
            break
    return Text("\n").join(_columns(cells, width))


def _columns(cells: list[Text], width: int) -> list[Text]:
    """`cells` in columns filled top to bottom, each as wide as its widest cell: as many
    columns as fit in `width` (as `ls` lays out names)."""
    lens = [cell.cell_len for cell in cells]
    most = max(1, min(len(cells), (width + 2) // (min(lens, default=0) + 2)))  # no more fit
    for cols in range(most, 0, -1):
        rows = math.ceil(len(cells) / cols)
        starts = range(0, len(cells), rows)
        widths = [max(lens[i : i + rows]) for i in starts]
        if sum(widths) + 2 * (len(widths) - 1) <= width or cols == 1:
            break
    lines = []
    for r in range(rows):
        line = Text()
        for start, w in zip(starts, widths):
            if start + r < min(start + rows, len(cells)):
                line.append_text(cells[start + r])
                line.append(" " * (w - lens[start + r] + 2))
        line.rstrip()
        lines.append(line)
    return lines


def _flow(cells: list[Text], width: int, gap: int = 2) -> list[Text]:
    """`cells` one after the other, `gap` spaces apart, a new line when the next does not fit."""
    lines = [Text()]
    for cell in cells:
        if lines[-1].cell_len and lines[-1].cell_len + gap + cell.cell_len > width:
            lines.append(Text())
        if lines[-1].cell_len:
            lines[-1].append(" " * gap)
        lines[-1].append_text(cell)
    return lines


# ------------------------------------------------------------------ fluents
def fluents_text(model: ConsoleModel, width: int) -> Text:
    """The fluents with their update rates, then the SRC's door beliefs."""
    values = model.fluent_values()
    cells = [
        Text.assemble(
            name,
            " ",
            (str(values.get(name, "-")).ljust(VALUE_W), "bold"),
            (f"{model.rate(name):>3.0f}Hz", "dim"),
        )
        for name in FLUENTS
    ]
    lines = _columns(cells, width)
    if len(lines) == len(cells):  # one column: the pane is narrow, so pack them instead
        lines = _flow(cells, width)
    return Text("\n").join([*lines, *door_beliefs_lines(model.door_beliefs, width)])


def door_beliefs_lines(doors: dict[str, dict[str, Any]], width: int) -> list[Text]:
    """The SRC's beliefs about the doors it has seen and is no longer sure of: P(open), drifting
    back to the map's prior as the evidence ages (a door just seen is on the map); a believed
    state in colour, one forgotten dim. As many lines of `width` as they take."""
    shown = [(room, b) for room, b in sorted(doors.items()) if 0.005 < b.get("p_open", 0.0) < 0.995]
    cells = [Text("P(open)")]
    for room, b in shown:
        style = {"open": "green", "closed": "red"}.get(b.get("state") or "", "dim")
        cells.append(Text(f"{room} {b.get('p_open', 0.0):.2f}".replace(" 0.", " ."), style))
    if not shown:
        cells.append(Text("of the doors seen: as seen", "dim"))
    return _flow(cells, width, gap=1)


# ------------------------------------------------------------------ requests and events
def requests_text(requests: list[dict[str, Any]]) -> Text:
    """One line a request: id, status, item → destination (and where it lies while pending)."""
    if not requests:
        return Text("no requests", style="dim")
    lines = []
    for r in requests:
        status = r.get("status", "?")
        if status == "pending":
            status = "on board" if r.get("picked_up_at") else "to fetch"
        line = Text.assemble(
            (f"{r.get('id')} ", "bold"),
            (f"{status} ", STATUS_STYLES.get(r.get("status", ""), "")),
            f"{r.get('item')} → {r.get('to')}",
        )
        if r.get("status") == "pending" and not r.get("picked_up_at") and r.get("at"):
            line.append(f" from {r['at']}", "dim")
        if r.get("reason"):
            line.append(f" ({r['reason']})", "red")
        lines.append(line)
    return Text("\n").join(lines)


def _detail(data: dict[str, Any]) -> str:
    if set(data) == {"text"}:
        return str(data["text"])
    return " ".join(f"{k}={v if isinstance(v, str) else json.dumps(v)}" for k, v in data.items())


def event_text(ev: Event) -> Text:
    return Text.assemble(
        (f"{ev.t:7.1f} ", "dim"), (f"{ev.kind:<17}", EVENT_STYLES.get(ev.kind, "")), " ", _detail(ev.data)
    )


def event_matches(ev: Event, needle: str) -> bool:
    """Whether the event's line holds `needle` (case-insensitive; an empty filter shows all)."""
    return not needle or needle.lower() in f"{ev.kind} {_detail(ev.data)}".lower()


# ------------------------------------------------------------------ plans and task trees
@dataclass
class Outline:
    """One line of an indented text (RPL plan, task tree) and the lines nested under it."""

    label: str
    children: list[Outline] = field(default_factory=list)


def outline(text: str) -> list[Outline]:
    """The top-level lines of an indented text, each with its nested lines."""
    roots: list[Outline] = []
    stack: list[tuple[int, Outline]] = []
    for line in (text or "").splitlines():
        body = line.lstrip(" ")
        if not body:
            continue
        indent = len(line) - len(body)
        node = Outline(body.rstrip())
        while stack and stack[-1][0] >= indent:
            stack.pop()
        (stack[-1][1].children if stack else roots).append(node)
        stack.append((indent, node))
    return roots


def opened_by_default(roots: list[Outline], target: str = ACTIVE) -> set[tuple[str, ...]]:
    """The label paths to open at first: every node on the way to the ones naming `target`,
    and those (the plan's own jobs), so the robot's errands show without unfolding."""
    paths: set[tuple[str, ...]] = set()

    def visit(node: Outline, path: tuple[str, ...]) -> bool:
        here = (*path, node.label)
        found = target in node.label
        if found:
            paths.add(here)
        for child in node.children:
            found = visit(child, here) or found
        if found:
            paths.add(here)
        return found

    for root in roots:
        visit(root, ())
    return paths


def task_label(line: str) -> Text:
    """A task tree line (`status [span] node-head`) with its status in colour."""
    status, _, rest = line.partition(" ")
    return Text.assemble((status, STATUS_STYLES.get(status, "")), " ", rest.strip())


def running_tasks(tree: str) -> list[str]:
    """The innermost running tasks of the task tree text (`status [span] node-head` lines,
    indented by depth): what the robot does now, deepest first."""
    rows = []
    for line in (tree or "").splitlines():
        body = line.lstrip(" ")
        status, _, rest = body.partition(" ")
        head = rest.split("] ", 1)[-1].strip() if rest.lstrip().startswith("[") else rest.strip()
        rows.append(((len(line) - len(body)) // 2, status, head))

    def running_below(i: int) -> bool:
        depth = rows[i][0]
        for d, status, _head in rows[i + 1 :]:
            if d <= depth:
                return False
            if status == "running":
                return True
        return False

    leaves = [
        (depth, head)
        for i, (depth, status, head) in enumerate(rows)
        if status == "running" and not running_below(i)
    ]
    leaves.sort(key=lambda leaf: -leaf[0])  # stable: the work of the moment before standing waits
    return [f"▶ {head}" for _depth, head in leaves]
