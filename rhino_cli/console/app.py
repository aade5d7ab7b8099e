"""The console's screen (Textual): the map, the panes, the key bindings, the confirmations.

Nothing here runs per message. A timer draws the three parts of the screen in turn (the map,
the side panes, the bottom panes), each four times a second, and only the panes whose version
in the model moved: the module list at most once a second, the fluents twice, the events once,
the plan and task trees (a few hundred nodes, rebuilt keeping what the operator unfolded) every
two seconds and only while their tab shows — so the console's cost does not grow with the
system's speed. In the steady state nothing lays the screen out anew (Textual then reflows
every widget): the text panes keep their tallest height, the event log is a widget of fixed
size, the map repaints the rows that changed. Every action asks for its arguments, then for a
yes (a modal dialog), then runs on a worker thread and reports in the event log; in a replay
there are no actions, and the keys move a time slider.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import signal
import sys
import time
from collections import deque
from collections.abc import Callable
from typing import Any, Generic, TypeVar

from rich.cells import cell_len
from rich.segment import Segment
from rich.style import Style
from rich.text import Text
from textual import events, on
from textual.app import App, ComposeResult
from textual.binding import Binding
from textual.containers import Horizontal, Vertical, VerticalScroll
from textual.css.query import NoMatches
from textual.geometry import Region
from textual.message import Message
from textual.screen import ModalScreen
from textual.strip import Strip
from textual.suggester import SuggestFromList
from textual.visual import visualize
from textual.widget import Widget
from textual.widgets import Button, Footer, Input, Label, Static, TabbedContent, TabPane, Tree
from textual.widgets.tree import TreeNode

from rhino_cli.console import actions, panes
from rhino_cli.console.live import LiveFeed
from rhino_cli.console.mapview import LEGEND, MapView
from rhino_cli.console.model import (
    EVENTS,
    EVENTS_KEPT,
    FLUENTS,
    MAP,
    MODULES,
    PLAN,
    REQUESTS,
    TASKS,
    ConsoleModel,
)
from rhino_cli.console.replay import Cursor, Timeline

REFRESH = 4.0  # Hz: the most each part of the screen is redrawn
PLAN_EVERY = 2.0  # wall s: the most often the plan and task trees are rebuilt
MODULES_EVERY = 1.0  # wall s: the most often the module list is drawn (heartbeats come every second)
FLUENTS_EVERY = 0.5  # wall s: the most often the fluents are drawn
EVENTS_EVERY = 1.0  # wall s: the most often new events are written
RATES_EVERY = 1.0  # wall s: the fluents are drawn at least this often (their rates decay unseen)
PLAY_SPEEDS = (1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0)  # sim s a wall s in a replay
PLAY_SPEED = 10.0
NOTE_SECONDS = 4.0  # wall s an action's outcome shows as a notification (it stays in the event log)
V = TypeVar("V")
LIVE_ACTIONS = {"kill", "restart", "door", "request", "mail", "pause"}
REPLAY_ACTIONS = {"play", "seek", "speed"}


class MapPane(Widget):
    """The map, drawn to the pane's size (a new size draws it anew). A frame repaints only the
    rows that changed: the robot, its path and a door are a few rows of the map."""

    def __init__(self, model: ConsoleModel, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.model = model
        self.view = MapView()
        self._strips: list[Strip] = []
        self._rows: list[tuple[list[str], list[str]]] = []  # what each strip shows: chars, styles
        self._styles: dict[str, Style] = {}
        self._drawn_as: tuple[Style, int, int] | None = None  # the base style and size of the strips

    def redraw(self) -> None:
        width, height = self.size
        if width <= 0 or height <= 0:
            return
        with self.model.lock:
            canvas = self.view.draw(self.model, width, height)
        base = self.rich_style
        whole = (base, canvas.width, canvas.height) != self._drawn_as
        if whole:
            self._drawn_as, self._styles = (base, canvas.width, canvas.height), {}
            self._strips, self._rows = [Strip.blank(width)] * canvas.height, [([], [])] * canvas.height
        changed = []
        for r in range(canvas.height):
            row = (canvas.chars[r], canvas.styles[r])
            if row == self._rows[r]:
                continue
            segments = []
            for text, style in canvas.runs(r):
                if style not in self._styles:
                    self._styles[style] = base + Style.parse(style) if style else base
                segments.append(Segment(text, self._styles[style]))
            self._strips[r], self._rows[r] = Strip(segments, width), row
            changed.append(Region(0, r, width, 1))
        if whole:
            self.refresh()
        elif changed:
            self.refresh(*changed)

    def on_resize(self, _event: events.Resize) -> None:
        self.redraw()

    def render_line(self, y: int) -> Strip:
        return self._strips[y] if y < len(self._strips) else Strip.blank(self.size.width, self.rich_style)


class TextPane(Static):
    """A pane of text that lays the screen out anew only when it grows: it keeps the height of
    its tallest text so far (a shorter one leaves blank lines), so a new text repaints this pane
    alone. A layout reflows every widget, which at four frames a second would be most of what the
    console costs; a new size of the terminal starts the count again."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self._shown: Text | None = None
        self._tallest = 0
        self._width = -1

    def show(self, text: Text) -> None:
        width = self.content_size.width
        if text == self._shown and width == self._width:
            return
        if width != self._width:
            self._width, self._tallest = width, 0
        height = self._height(text, width)
        grows = height > self._tallest or not width
        if grows:
            self._tallest = height
            self.styles.min_height = height
        self._shown = text
        self.update(text, layout=grows)

    def _height(self, text: Text, width: int) -> int:
        """The lines `text` takes at `width`: one a line if none is wider (the panes' texts are
        made to fit) or it does not wrap, else as Textual wraps it."""
        if not width:
            return 0
        lines = text.plain.split("\n")
        if text.no_wrap or all(cell_len(line) <= width for line in lines):
            return len(lines)
        return visualize(self, text, markup=False).get_height(self.styles, width)


class OutlineTree(Tree[tuple[str, ...]]):
    """An indented text (plan, task tree) as a foldable tree. Rebuilt with each new text, it
    keeps the nodes the operator opened (by their label paths); at first it opens the way to
    the lines naming `target`."""

    def __init__(self, label: Callable[[str], Text], target: str, empty: str, **kwargs: Any) -> None:
        super().__init__("", **kwargs)
        self.show_root = False
        self.guide_depth = 2
        self._label, self._target, self._empty = label, target, empty
        self._built = False

    def _opened(self) -> set[tuple[str, ...]]:
        out: set[tuple[str, ...]] = set()
        stack: list[TreeNode[tuple[str, ...]]] = [self.root]
        while stack:
            node = stack.pop()
            if node.is_expanded and node.data is not None:
                out.add(node.data)
            stack.extend(node.children)
        return out

    def _to_top(self, node: TreeNode[tuple[str, ...]]) -> None:
        """The cursor on `node`, which shows at the top left (a plan nests deep)."""
        self.move_cursor(node, animate=False)
        depth = len(node.data or ()) - 1
        self.scroll_to(x=max(0, (depth - 1) * self.guide_depth), y=node.line, animate=False)

    def show(self, text: str) -> None:
        roots = panes.outline(text)
        opened = self._opened() if self._built else panes.opened_by_default(roots, self._target)
        scroll = self.scroll_y
        self.clear()
        first: list[TreeNode[tuple[str, ...]]] = []

        def add(parent: TreeNode[tuple[str, ...]], node: panes.Outline, path: tuple[str, ...]) -> None:
            here = (*path, node.label)
            if not node.children:
                leaf = parent.add_leaf(self._label(node.label), here)
            else:
                leaf = parent.add(self._label(node.label), here, expand=here in opened)
                for child in node.children:
                    add(leaf, child, here)
            if not first and self._target in node.label:
                first.append(leaf)

        for root in roots:
            add(self.root, root, ())
        if not roots:
            self.root.add_leaf(Text(self._empty, style="dim"))
        elif not self._built:
            self._built = True
            if first:
                self.call_after_refresh(self._to_top, first[0])
            return
        self.call_after_refresh(self.scroll_to, y=scroll, animate=False)


class Said(Message, Generic[V]):
    """A widget's message that carries one value."""

    def __init__(self, value: V) -> None:
        super().__init__()
        self.value = value


class LogView(Widget, can_focus=True):
    """Lines of text that follow the newest one until scrolled back (the wheel, or ↑ ↓ PgUp PgDn
    Home End while it has the focus). It has no virtual size and no scroll bar: new lines repaint
    this pane alone, where a RichLog's growing virtual size lays the whole screen out anew."""

    BINDINGS = [
        Binding("up", "scroll(-1)", show=False),
        Binding("down", "scroll(1)", show=False),
        Binding("pageup", "scroll(-1, True)", show=False),
        Binding("pagedown", "scroll(1, True)", show=False),
        Binding("home", "scroll(-1000000)", show=False),
        Binding("end", "scroll(1000000)", show=False),
    ]
    WHEEL = 3  # lines a turn of the wheel scrolls

    class Scrolled(Said[int]):
        """Scrolled to `value` lines back from the newest."""

    def __init__(self, kept: int, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.lines: deque[Text] = deque(maxlen=kept)
        self.back = 0  # how many lines the newest one is below the pane (0: following)

    def clear(self) -> None:
        self.lines.clear()
        self._go_back(0)

    def write(self, texts: list[Text]) -> None:
        if not texts:
            return
        self.lines.extend(texts)
        if self.back:  # scrolled back: the lines shown stay where they are
            self._go_back(self.back + len(texts))
        else:
            self.refresh()

    def _go_back(self, back: int) -> None:
        back = min(max(0, back), max(0, len(self.lines) - self.size.height))
        if back != self.back:
            self.back = back
            self.post_message(self.Scrolled(back))
        self.refresh()

    def action_scroll(self, lines: int, pages: bool = False) -> None:
        self._go_back(self.back - lines * (max(1, self.size.height - 1) if pages else 1))

    def on_mouse_scroll_up(self, event: events.MouseScrollUp) -> None:
        event.stop()
        self.action_scroll(-self.WHEEL)

    def on_mouse_scroll_down(self, event: events.MouseScrollDown) -> None:
        event.stop()
        self.action_scroll(self.WHEEL)

    def render_line(self, y: int) -> Strip:
        width, height = self.size
        i = max(0, len(self.lines) - height - self.back) + y
        base = self.rich_style
        if i >= len(self.lines):
            return Strip.blank(width, base)
        segments = Segment.apply_style(self.lines[i].render(self.app.console, end=""), base)
        return Strip(segments).crop_extend(0, width, base)


class EventLog(Vertical):
    """The SRC's trace (and the operator's actions), scrollable, filtered by the text typed in."""

    def __init__(self, model: ConsoleModel, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.model = model
        self.needle = ""
        self._seq = 0
        self._loaded = -1

    def compose(self) -> ComposeResult:
        yield Input(placeholder="filter the events ( / )", id="filter")
        yield LogView(EVENTS_KEPT, id="log")

    @on(Input.Changed, "#filter")
    def _filter(self, event: Input.Changed) -> None:
        self.needle = event.value.strip()
        self._loaded = -1
        self.sync()

    @on(LogView.Scrolled)
    def _scrolled(self, event: LogView.Scrolled) -> None:
        self.border_subtitle = f"{event.value} newer below · End follows" if event.value else None

    def sync(self) -> None:
        with self.model.lock:
            redraw = self._loaded != self.model.history_loaded
            new = []
            for ev in reversed(self.model.events):
                if ev.seq <= self._seq and not redraw:
                    break
                new.append(ev)
            self._loaded = self.model.history_loaded
        new.reverse()
        log = self.query_one(LogView)
        if redraw:
            log.clear()
        log.write([panes.event_text(ev) for ev in new if panes.event_matches(ev, self.needle)])
        if new:
            self._seq = new[-1].seq


class TimeSlider(Widget):
    """Where a replay is in its recording; a click moves there."""

    DEFAULT_CSS = "TimeSlider { height: 1; }"

    class Seek(Said[float]):
        """Go to sim time `value`."""

    def __init__(self, cursor: Cursor, **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.cursor = cursor
        self.speed = 0.0  # 0: paused

    def _ends(self) -> tuple[str, str]:
        state = "▶" if self.speed else "‖"
        left = f" {state} {self.cursor.at:7.1f} s "
        right = f" {self.cursor.timeline.end:.1f} s" + (f" ×{self.speed:g} " if self.speed else " paused ")
        return left, right

    def render(self) -> Text:
        left, right = self._ends()
        span = self.cursor.timeline.end - self.cursor.timeline.start
        bar = max(1, self.size.width - len(left) - len(right))
        done = (self.cursor.at - self.cursor.timeline.start) / span if span > 0 else 1.0
        pos = min(bar - 1, int(done * bar))
        return Text.assemble(
            left, ("━" * pos, "bold cyan"), ("●", "bold"), ("─" * (bar - pos - 1), "dim"), right
        )

    def on_click(self, event: events.Click) -> None:
        left, right = self._ends()
        bar = max(1, self.size.width - len(left) - len(right))
        frac = min(1.0, max(0.0, (event.x - len(left)) / bar))
        tl = self.cursor.timeline
        self.post_message(self.Seek(tl.start + frac * (tl.end - tl.start)))


class Confirm(ModalScreen[bool]):
    """Yes or no to one action, its command line shown."""

    AUTO_FOCUS = "#no"
    BINDINGS = [
        Binding("y", "answer(True)", "yes"),
        Binding("n", "answer(False)", "no"),
        Binding("escape", "answer(False)", "no"),
    ]

    def __init__(self, question: str) -> None:
        super().__init__()
        self.question = question

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.question)
            with Horizontal(classes="buttons"):
                yield Button("Yes (y)", id="yes", variant="error")
                yield Button("No (n)", id="no", variant="primary")

    def on_button_pressed(self, event: Button.Pressed) -> None:
        self.dismiss(event.button.id == "yes")

    def action_answer(self, yes: bool) -> None:
        self.dismiss(yes)


class Ask(ModalScreen["str | None"]):
    """One line of arguments for an action, with completions (→ takes one); Esc gives up."""

    AUTO_FOCUS = "Input"
    BINDINGS = [Binding("escape", "give_up", "cancel")]

    def __init__(self, prompt: str, placeholder: str, suggestions: list[str]) -> None:
        super().__init__()
        self.prompt, self.placeholder, self.suggestions = prompt, placeholder, suggestions

    def compose(self) -> ComposeResult:
        with Vertical(classes="dialog"):
            yield Label(self.prompt)
            yield Input(
                placeholder=self.placeholder,
                suggester=SuggestFromList(self.suggestions, case_sensitive=False),
            )

    @on(Input.Submitted)
    def _submitted(self, event: Input.Submitted) -> None:
        self.dismiss(event.value.strip() or None)

    def action_give_up(self) -> None:
        self.dismiss(None)


Plan = tuple[str, Callable[[], actions.Outcome]] | str  # (question, what to run) or what is wrong


class ConsoleApp(App[None]):
    """The console of a live system (`feed`) or of a recording (`cursor`)."""

    TITLE = "rhino console"
    ENABLE_COMMAND_PALETTE = False
    AUTO_FOCUS = None  # the keys are the console's until the operator picks a pane (Tab, a click, /)
    CSS = """
    #top { height: 3fr; }
    #bottom { height: 2fr; }
    #map-box { width: 3fr; border: round $primary; }
    #clock { height: 1; }
    #map { height: 1fr; }
    #side { width: 2fr; }
    #modules-box, #fluents-box, #plans, #requests-box, #events { border: round $secondary; }
    #modules-box { height: 1fr; }
    #fluents-box { height: auto; max-height: 50%; }
    #plans { width: 2fr; }
    #requests-box { width: 1fr; }
    #events { width: 2fr; }
    #running { height: auto; max-height: 3; }
    #tabs, #tabs ContentSwitcher, #tabs TabPane, OutlineTree { height: 1fr; }
    #tabs TabPane { padding: 0; }
    #filter { border: none; height: 1; padding: 0 1; }
    #log { height: 1fr; }
    Ask, Confirm { align: center middle; }
    .dialog { width: 80%; max-width: 110; height: auto; padding: 1 2; }
    .dialog { border: thick $accent; background: $surface; }
    .buttons { height: auto; margin-top: 1; }
    .buttons Button { margin-right: 2; }
    """
    BINDINGS = [
        Binding("q", "quit", "quit"),
        Binding("ctrl+c", "quit", "quit", show=False, priority=True),  # as a terminal program does
        Binding("k", "kill", "kill"),
        Binding("r", "restart", "restart"),
        Binding("d", "door", "door"),
        Binding("n", "request", "request"),
        Binding("m", "mail", "mail"),
        Binding("p", "pause", "pause/run"),
        Binding("space", "play", "play/pause"),
        Binding("left", "seek(-5)", "-5s"),
        Binding("right", "seek(5)", "+5s"),
        Binding("shift+left", "seek(-60)", "-60s", show=False),
        Binding("shift+right", "seek(60)", "+60s", show=False),
        Binding("minus", "speed(-1)", "slower"),
        Binding("plus", "speed(1)", "faster"),
        Binding("t", "tab", "plan/tasks"),
        Binding("slash", "filter", "filter"),
        Binding("escape", "unfocus", "keys", show=False),
    ]

    def __init__(
        self,
        model: ConsoleModel,
        feed: LiveFeed | None = None,
        cursor: Cursor | None = None,
        duration: float | None = None,
    ) -> None:
        super().__init__()
        self.model, self.feed, self.cursor, self.duration = model, feed, cursor, duration
        self.speed = PLAY_SPEED if cursor is not None else 0.0
        self._drawn: dict[str, int] = {}  # the version of what each pane shows
        self._at: dict[str, float] = {}  # when each pane was drawn (monotonic s)
        self._phase = 0  # the part of the screen drawn last (see `tick`)
        self._title = ""
        self._moved: dict[str, str] = {}  # room -> how the console last left its door (the worker's)

    # ------------------------------------------------------------------ layout
    def compose(self) -> ComposeResult:
        with Horizontal(id="top"):
            with Vertical(id="map-box"):
                yield TextPane(id="clock")
                yield MapPane(self.model, id="map")
            with Vertical(id="side"):
                with VerticalScroll(id="modules-box"):
                    yield TextPane(id="modules")
                with VerticalScroll(id="fluents-box"):
                    yield TextPane(id="fluents")
        with Horizontal(id="bottom"):
            with Vertical(id="plans"):
                yield TextPane(id="running")
                with TabbedContent(id="tabs"):
                    with TabPane("plan", id="plan-tab"):
                        yield OutlineTree(Text, panes.ACTIVE, "waiting for the SRC's plan ...", id="plan")
                    with TabPane("tasks", id="tasks-tab"):
                        yield OutlineTree(panes.task_label, "running", self._no_tasks(), id="tasks")
            with VerticalScroll(id="requests-box"):
                yield TextPane(id="requests")
            yield EventLog(self.model, id="events")
        if self.cursor is not None:
            yield TimeSlider(self.cursor, id="slider")
        yield Footer()

    def _no_tasks(self) -> str:
        live = self.cursor is None
        return (
            "waiting for the SRC's task tree ..."
            if live
            else "a recording has no task tree (asked of the SRC)"
        )

    def on_mount(self) -> None:
        # SIGTERM quits as q does, the terminal given back as it was (where signals can be had:
        # not on every platform, only in the main thread)
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            asyncio.get_running_loop().add_signal_handler(signal.SIGTERM, self.exit)
        self.query_one("#map-box").border_subtitle = LEGEND
        self.query_one("#modules-box").border_title = panes.MODULES_TITLE
        self.query_one("#fluents-box").border_title = "fluents · update rate"
        self.query_one("#plans").border_title = "plan · running tasks"
        self.query_one("#requests-box").border_title = "requests"
        self.query_one("#events").border_title = "events"
        self._sync_slider()
        self.set_interval(1.0 / REFRESH / 3, self.tick)
        if self.duration is not None:
            self.set_timer(self.duration, self.exit)
        if self.cursor is not None and self.cursor.timeline.notes:
            self.notify("; ".join(self.cursor.timeline.notes), title="recording", severity="warning")

    def on_unmount(self) -> None:
        with contextlib.suppress(NotImplementedError, RuntimeError, ValueError):
            asyncio.get_running_loop().remove_signal_handler(signal.SIGTERM)

    # ------------------------------------------------------------------ drawing
    def _due(self, pane: str, version: int, at_most: float = 0.0, at_least: float | None = None) -> bool:
        """Whether `pane` is to be drawn now: what it shows moved (`version`), or `at_least` s
        passed since it was last drawn — but never twice within `at_most` s."""
        now = time.monotonic()
        last = self._at.get(pane, -math.inf)
        if version == self._drawn.get(pane) and (at_least is None or now - last < at_least):
            return False
        if now - last < at_most:
            return False
        self._drawn[pane], self._at[pane] = version, now
        return True

    def tick(self) -> None:
        """One of the three parts of the screen, in turn: a frame repaints the box around all
        that changed in it, so the map, the side panes and the bottom panes each get frames of
        their own rather than all of them repainting most of the screen every time."""
        self._phase = (self._phase + 1) % 3
        try:
            (self._draw_map, self._draw_side, self._draw_bottom)[self._phase]()
        except NoMatches:  # a tick while the console closes and its widgets are taken down
            pass

    def _draw_map(self) -> None:
        if self.cursor is not None and self.speed:
            self.cursor.seek(self.cursor.at + self.speed / REFRESH, self.speed)
            self._sync_slider()
        if self._due(MAP, self.model.versions[MAP]):
            self.query_one(MapPane).redraw()
        self._map_title()

    def _draw_side(self) -> None:
        m, v = self.model, self.model.versions
        if self._due(MODULES, v[MODULES], MODULES_EVERY):
            box = self.query_one("#modules-box")
            with m.lock:
                text = panes.modules_text(m, box.content_size.width, box.content_size.height)
            self.query_one("#modules", TextPane).show(text)
        if self._due(FLUENTS, v[FLUENTS], FLUENTS_EVERY, at_least=RATES_EVERY):
            with m.lock:
                text = panes.fluents_text(m, self.query_one("#fluents-box").content_size.width)
            self.query_one("#fluents", TextPane).show(text)

    def _draw_bottom(self) -> None:
        m, v = self.model, self.model.versions
        if self._due(REQUESTS, v[REQUESTS]):
            with m.lock:
                text = panes.requests_text(m.requests)
            self.query_one("#requests", TextPane).show(text)
        if self._due("running", v[TASKS]):
            with m.lock:
                tasks = m.tasks
            running = panes.running_tasks(tasks)
            self.query_one("#running", TextPane).show(
                Text("\n".join(running) or "▶ -", no_wrap=True, overflow="ellipsis")
            )
        # the trees only while their tab shows (a rebuild lays the screen out anew)
        tab = self.query_one(TabbedContent).active
        if tab == "tasks-tab" and self._due(TASKS, v[TASKS], PLAN_EVERY):
            with m.lock:
                tasks = m.tasks
            self.query_one("#tasks", OutlineTree).show(tasks)
        if tab == "plan-tab" and self._due(PLAN, v[PLAN], PLAN_EVERY):
            with m.lock:
                plan = m.plan
            self.query_one("#plan", OutlineTree).show(plan)
        if self._due(EVENTS, v[EVENTS], EVENTS_EVERY):
            self.query_one(EventLog).sync()

    def _map_title(self) -> None:
        """The map's name on its border (it changes with the map only); sim time, speed and what
        the robot carries on the line under it (a line of its own: a new time every frame repaints
        that line, not the whole map)."""
        m = self.model
        with m.lock:
            name = (m.map or {}).get("name") or "map"
            sim, paused, held_for = m.sim, m.paused(), m.held_for
            carried = [
                r["item"] for r in m.requests if r.get("status") == "pending" and r.get("picked_up_at")
            ]
        if name != self._title:
            self._title = name
            self.query_one("#map-box").border_title = name
        line = Text(no_wrap=True, overflow="ellipsis")
        if sim is not None:
            line.append(f"t={sim.t:.1f} s", "bold")
            line.append("  PAUSED" if paused else f"  ×{sim.achieved:.1f}", "bold red" if paused else "")
            if held_for and not paused:
                line.append("  held for " + ", ".join(held_for), "yellow")
        if carried:
            line.append("  carrying " + ", ".join(carried), "bold yellow")
        self.query_one("#clock", TextPane).show(line)

    def _sync_slider(self) -> None:
        if self.cursor is not None:
            slider = self.query_one(TimeSlider)
            slider.speed = self.speed
            slider.refresh()

    # ------------------------------------------------------------------ bindings
    def check_action(self, action: str, parameters: tuple[object, ...]) -> bool | None:
        if action in LIVE_ACTIONS:
            return self.feed is not None
        if action in REPLAY_ACTIONS:
            return self.cursor is not None
        return True

    def action_unfocus(self) -> None:
        self.set_focus(None)

    def action_filter(self) -> None:
        self.query_one("#filter", Input).focus()

    def action_tab(self) -> None:
        tabs = self.query_one(TabbedContent)
        tabs.active = "tasks-tab" if tabs.active == "plan-tab" else "plan-tab"

    def action_play(self) -> None:
        assert self.cursor is not None
        if self.speed:
            self.speed = 0.0
        else:
            self.speed = PLAY_SPEED
            if self.cursor.at >= self.cursor.timeline.end:
                self.cursor.seek(self.cursor.timeline.start)
        self.cursor.seek(self.cursor.at, self.speed)
        self._sync_slider()

    def action_seek(self, by: float) -> None:
        assert self.cursor is not None
        self.cursor.seek(self.cursor.at + by, self.speed)
        self._sync_slider()

    def on_time_slider_seek(self, message: TimeSlider.Seek) -> None:
        self.action_seek(message.value - self.cursor.at if self.cursor is not None else 0.0)

    def action_speed(self, step: int) -> None:
        faster = [s for s in PLAY_SPEEDS if s > self.speed]
        slower = [s for s in PLAY_SPEEDS if s < self.speed]
        if step > 0 and faster:
            self.speed = faster[0]
        elif step < 0 and slower:
            self.speed = slower[-1]
        self._sync_slider()

    # ------------------------------------------------------------------ actions
    def _modules(self) -> list[str]:
        with self.model.lock:
            return sorted(self.model.modules)

    def _ask(
        self, prompt: str, placeholder: str, suggestions: list[str], plan: Callable[[str], Plan]
    ) -> None:
        """Arguments, then a yes, then the action on a worker thread."""

        def answered(text: str | None) -> None:
            if not text:
                return
            step = plan(text)
            if isinstance(step, str):
                self.notify(step, severity="error")
            else:
                self._confirm(*step)

        self.push_screen(Ask(prompt, placeholder, suggestions), answered)

    def _confirm(self, question: str, job: Callable[[], actions.Outcome]) -> None:
        def answered(yes: bool | None) -> None:
            if yes:
                self.run_worker(lambda: self._work(job), thread=True, group="actions", exit_on_error=False)

        self.push_screen(Confirm(question), answered)

    def _work(self, job: Callable[[], actions.Outcome]) -> None:
        try:
            outcome = job()
        except Exception as exc:  # an action's bug must not take the console down
            outcome = actions.Outcome(False, f"{type(exc).__name__}: {exc}")
        self.call_from_thread(self._report, outcome)

    def _report(self, outcome: actions.Outcome) -> None:
        self.model.note(outcome.text)
        self.notify(outcome.text, severity="information" if outcome.ok else "error", timeout=NOTE_SECONDS)

    def _module_plan(self, verb: str, run: Callable[[str], actions.Outcome]) -> Callable[[str], Plan]:
        def plan(name: str) -> Plan:
            if name not in self._modules():
                return f"no module {name!r}"
            return f"{verb} {name}?", lambda: run(name)

        return plan

    def action_kill(self) -> None:
        plan = self._module_plan("Kill (SIGKILL, as `rhino kill`; the HLI restarts it)", actions.kill)
        self._ask("kill which module?", "MODULE", self._modules(), plan)

    def action_restart(self) -> None:
        def run(name: str) -> actions.Outcome:
            with self.model.lock:
                state = self.model.modules.get(name, {}).get("state", "")
            return actions.restart(name, state)

        self._ask("restart which module?", "MODULE", self._modules(), self._module_plan("Restart", run))

    def action_door(self) -> None:
        with self.model.lock:
            rooms = sorted(d["name"] for d in (self.model.map or {}).get("doors", []))

        def plan(text: str) -> Plan:
            room, *rest = text.split()
            if room not in rooms or rest[1:] or (rest and rest[0] not in ("open", "close")):
                return f"door: ROOM [open|close], ROOM one of {', '.join(rooms)}"
            with self.model.lock:
                believed = self._moved.get(room) or self.model.door_state(room)
            state = rest[0] if rest else actions.toggled(believed)
            return (
                f"{state.capitalize()} the door of {room} (rhino world door {room} {state})?",
                lambda: self._moved_door(room, state),
            )

        self._ask("door: ROOM [open|close] (without: the other way round)", "A-120", rooms, plan)

    def _moved_door(self, room: str, state: str) -> actions.Outcome:
        """Move a door, and remember it: toggling it again undoes this, whatever the robot saw."""
        outcome = actions.door(room, state)
        if outcome.ok:
            self._moved[room] = "open" if state == "open" else "closed"
        return outcome

    def action_request(self) -> None:
        self._ask(
            "request: ITEM TO --at PLACE [--before HH:MM]  (as `rhino request`)",
            "red-letter michael-desk --at meeting-table",
            [],
            lambda text: (f"rhino request {text}?", lambda: actions.cli_with(["request"], text)),
        )

    def action_mail(self) -> None:
        self._ask(
            "mail: --from PERSON [--subject S] [--to ADDR] BODY  (as `rhino mail send`)",
            '--from wolfram "Bring the red letter on the meeting table to Michael\'s desk"',
            [],
            lambda text: (f"rhino mail send {text}?", lambda: actions.cli_with(["mail", "send"], text)),
        )

    def action_pause(self) -> None:
        assert self.feed is not None
        bus = self.feed.bus
        with self.model.lock:
            paused = self.model.paused()

        def job() -> actions.Outcome:
            outcome = actions.pause(bus, not paused)
            if outcome.ok:  # the title says so at once, not at the next ask of the world
                with self.model.lock:
                    self.model.world_paused = not paused
            return outcome

        self._confirm("Run sim time again?" if paused else "Pause sim time (the world's srv/pause)?", job)


def run(duration: float | None = None, replay: str | None = None) -> int:
    """`rhino console [--replay FILE] [--duration S]`."""
    headless = not sys.stdout.isatty()  # e.g. a script's `--duration`: no terminal to draw on
    if replay is not None:
        from modules.recorder.recording import RecordingError

        print(f"reading {replay} ...", file=sys.stderr, flush=True)
        try:
            cursor = Cursor(Timeline.read(replay))
        except RecordingError as exc:
            print(f"rhino console: {exc}", file=sys.stderr)
            return 2
        app = ConsoleApp(cursor.model, cursor=cursor, duration=duration)
        app.run(headless=headless)
        return app.return_code or 0
    model = ConsoleModel()
    feed = LiveFeed(model)
    try:
        app = ConsoleApp(model, feed=feed, duration=duration)
        app.run(headless=headless)
    finally:
        feed.close()
    return app.return_code or 0
