"""`rhino report`: one run on one page — an HTML file with a summary table and a figure.

A run's result JSON says what ended how; a recording also says where the robot went, what it
believed and when the world changed around it. The report reads either (plain files, no bus) and
draws what the source holds, on the sim-time axis the system runs on:

(a) the map with the true and the estimated path, the doors that moved, collisions and the
    places of the hand-overs and failures (a recording only);
(b) a Gantt chart of the requests — waiting, travelling, handing over, on board — with their
    deliveries and failures, replayed from the SRC's trace;
(c) the localization error (estimate against ground truth at the same sim time) and the
    ambiguity (a recording only);
(d) the modules that went down and were restarted.

The figure is drawn once (matplotlib's Agg canvas, no pyplot state) and embedded in the HTML as
base64 PNG, so the page is one self-contained file to mail or attach to an issue. A recording
whose end was cut off (its recorder killed) is reported as far as it reads, and says so.
"""

from __future__ import annotations

import base64
import html
import io
import json
import math
from collections import defaultdict
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from mcap.writer import MCAP0_MAGIC

from modules.recorder import views
from modules.recorder.recording import Recording, RecordingError
from tcx import codec, topics
from tcx.schema import plain

if TYPE_CHECKING:
    from matplotlib.artist import Artist
    from matplotlib.axes import Axes
    from matplotlib.patches import Rectangle

# the bus topics the report reads, by key (their JSON views preferred, raw msgpack otherwise)
READ = {
    t.key: t
    for t in (
        topics.MAP,
        topics.POSE,
        topics.WORLD_TRUTH,
        topics.WORLD_EVENTS,
        topics.SRC_TRACE,
        topics.SRC_REQUESTS,
        topics.MODULES,
    )
}

PHASE_COLOURS = {
    "waiting": "lightgrey",  # received, not yet picked up, the robot busy elsewhere
    "travelling": "tab:blue",  # the robot driving to this request's next place
    "hand-over": "tab:orange",  # at the place: speech, waiting for the person's button
    "on board": "khaki",  # picked up, the robot busy elsewhere (e.g. an opportunity waiting)
}
# SRC trace kind -> the mark a request's row gets
MARK_OF = {"deliver": "delivered", "failure": "failure", "request-cancelled": "cancelled"}
DPI = 100
CAPTIONS = {  # panel -> what its colours and marks mean (the HTML's caption of the figure)
    "a": "(a) black: walls, brown: doorways; blue: the true path, orange dashes: the estimate.",
    "b": "(b) per request: waiting (grey), travelling to its place (blue), handing over (orange), on board "
    "while the robot serves others (khaki); dotted: a door moved.",
    "c": "(c) distance between the estimate and the true position at the estimate's sim time; ambiguity: "
    "the number of position hypotheses; grey: not localized.",
    "d": "(d) red: the time a module was down (HLI state or liveliness), dots: restarts.",
}
RECORDING_ADDS = (
    "A recording (<code>rhino run --record FILE</code>) adds the map with the true and the "
    "estimated path, where doors moved, collisions and hand-overs happened, and the "
    "localization error and ambiguity over time."
)


class ReportError(ValueError):
    """A source that cannot be reported on, or an output that cannot be written: one line
    naming the file and the problem."""


@dataclass(frozen=True)
class ReportSummary:
    """The figures of a run the report's table shows (None: the source does not tell)."""

    source: str
    name: str  # the scenario's (or the recording's file name: a recording does not say)
    duration: float | None  # sim s
    distance: float | None  # m driven (ground truth)
    requests: int
    delivered: int
    failed: int  # failed or rejected
    collisions: int | None
    loc_error_mean: float | None  # m
    loc_error_max: float | None  # m
    restarts: int
    truncated: tuple[str, ...] = ()  # "<file>: <problem>" per part that ends early

    def rows(self) -> list[tuple[str, str]]:
        """(label, value) lines: the HTML table's and `rhino report`'s."""
        return [
            ("run", self.name),
            ("duration", _num(self.duration, "sim s")),
            ("distance driven", _num(self.distance, "m")),
            ("requests", f"{self.requests} ({self.delivered} delivered, {self.failed} failed)"),
            ("collisions", _num(self.collisions)),
            ("localization error", self._loc_error()),
            ("module restarts", str(self.restarts)),
        ]

    def _loc_error(self) -> str:
        if self.loc_error_mean is None or self.loc_error_max is None:
            return "-"
        return f"mean {self.loc_error_mean:.2f} m, max {self.loc_error_max:.2f} m"

    def brief(self) -> str:
        """One line's worth: what `rhino run --report` prints after the file name."""
        loc = "" if self.loc_error_mean is None else f", localization error {self.loc_error_mean:.2f} m"
        return (
            f"{self.requests} requests, {self.delivered} delivered, {self.failed} failed, "
            f"{_num(self.collisions)} collisions{loc}, {self.restarts} restarts"
        )


def _num(value: float | None, unit: str = "", digits: int = 1) -> str:
    if value is None:
        return "-"
    text = str(value) if isinstance(value, int) else f"{value:.{digits}f}"
    return f"{text} {unit}".strip()


# ---------------------------------------------------------------- what a run holds
@dataclass
class Run:
    """A run as the report draws it, from a recording or a result JSON (empty where the
    source does not tell). Times are sim s."""

    name: str
    source: str
    recording: bool  # from a recording (else a result JSON: no map, paths or poses)
    end: float
    events: list[dict[str, Any]] = field(default_factory=list)  # SRC trace, flat as in the result
    requests: list[dict[str, Any]] = field(default_factory=list)
    map: dict[str, Any] | None = None
    truth: np.ndarray = field(default_factory=lambda: np.empty((0, 3)))  # t, x, y
    estimate: np.ndarray = field(default_factory=lambda: np.empty((0, 5)))  # t, x, y, ambiguity, localized
    collisions: list[tuple[float, float, float]] = field(default_factory=list)  # t, x, y
    door_moves: list[dict[str, Any]] = field(default_factory=list)  # world door-moved events
    down: dict[str, list[tuple[float, float]]] = field(default_factory=dict)  # module -> intervals
    restarts: list[tuple[float, str]] = field(default_factory=list)
    restart_count: int = 0
    distance: float | None = None
    collision_count: int | None = None
    duration: float | None = None
    truncated: list[str] = field(default_factory=list)

    def loc_error(self) -> np.ndarray:
        """(t, error m) of every estimate within the span of the ground truth, the true position
        interpolated at the estimate's own sim time (the time of the data it is an estimate of)."""
        if len(self.truth) < 2 or not len(self.estimate):
            return np.empty((0, 2))
        tt, est = self.truth, self.estimate
        est = est[(est[:, 0] >= tt[0, 0]) & (est[:, 0] <= tt[-1, 0])]
        x = np.interp(est[:, 0], tt[:, 0], tt[:, 1])
        y = np.interp(est[:, 0], tt[:, 0], tt[:, 2])
        return np.column_stack([est[:, 0], np.hypot(est[:, 1] - x, est[:, 2] - y)])

    def true_position(self, t: float) -> tuple[float, float] | None:
        if not len(self.truth):
            return None
        return float(np.interp(t, self.truth[:, 0], self.truth[:, 1])), float(
            np.interp(t, self.truth[:, 0], self.truth[:, 2])
        )

    def summary(self) -> ReportSummary:
        err = self.loc_error()[:, 1]
        status = [r.get("status") for r in self.requests]
        return ReportSummary(
            source=self.source,
            name=self.name,
            duration=self.duration,
            distance=self.distance,
            requests=len(self.requests),
            delivered=status.count("delivered"),
            failed=status.count("failed") + status.count("rejected"),
            collisions=self.collision_count,
            loc_error_mean=float(err.mean()) if len(err) else None,
            loc_error_max=float(err.max()) if len(err) else None,
            restarts=self.restart_count,
            truncated=tuple(self.truncated),
        )


def load(source: Path) -> Run:
    """The run `source` holds: an MCAP recording or a result JSON, told apart by their first bytes."""
    try:
        with open(source, "rb") as stream:
            head = stream.read(64)
    except FileNotFoundError:
        raise ReportError(f"{source}: no such file") from None
    except OSError as exc:
        raise ReportError(f"{source}: cannot read it ({exc.strerror})") from None
    if not head:
        raise ReportError(f"{source}: empty file")
    if head.startswith(MCAP0_MAGIC):
        try:
            return from_recording(Recording(source))
        except RecordingError as exc:  # a later part of the recording is not MCAP
            raise ReportError(str(exc)) from None
    if not head.lstrip().startswith(b"{"):
        raise ReportError(f"{source}: neither an MCAP recording nor a run result (JSON)")
    try:
        result = json.loads(source.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ReportError(f"{source}: not a run result (invalid JSON: {exc})") from None
    if not isinstance(result, dict) or "scenario" not in result:
        raise ReportError(f"{source}: not a run result (no 'scenario' in it)")
    return from_result(result, str(source))


def from_result(result: dict[str, Any], source: str) -> Run:
    """A run from the JSON `rhino run --json` prints: its requests, trace and totals, no paths."""
    events = [e for e in result.get("events") or [] if isinstance(e, dict) and "t" in e]
    transitions = [
        (e["t"], str(e.get("module")), e["kind"] == "module-up")
        for e in events
        if e["kind"] in ("module-down", "module-up")
    ]
    restarts = ((result.get("modules") or {}).get("restarts")) or {}
    robot = result.get("robot") or {}
    end = result.get("sim_time") or max((e["t"] for e in events), default=0.0)
    return Run(
        name=str(result.get("scenario")),
        source=source,
        recording=False,
        end=float(end),
        events=events,
        requests=list(result.get("requests") or []),
        down=_intervals(transitions, end),
        restarts=[(t, m) for t, m, up in transitions if up],
        restart_count=sum(restarts.values()),
        distance=robot.get("distance"),
        collision_count=robot.get("collisions"),
        duration=result.get("sim_time"),
    )


def _messages(
    recording: Recording,
) -> tuple[dict[str, list[tuple[float, dict[str, Any]]]], list[tuple[float, str, bool]]]:
    """The messages of the topics the report reads, as (log time, fields) by key, and the
    liveliness tokens (log time, module, alive). A key's JSON view is taken where it was
    recorded; otherwise its raw samples are decoded."""
    viewed: dict[str, list[tuple[float, dict[str, Any]]]] = defaultdict(list)
    raw: dict[str, list[tuple[float, bytes]]] = defaultdict(list)
    alive: list[tuple[float, str, bool]] = []
    for e in recording.entries():
        if e.topic == views.ALIVE_CHANNEL:
            token = json.loads(e.data)
            alive.append((e.log_time, str(token["module"]), bool(token["alive"])))
        elif e.encoding == "json" and e.topic.removeprefix(views.VIEW_PREFIX) in READ:
            viewed[e.topic.removeprefix(views.VIEW_PREFIX)].append((e.log_time, json.loads(e.data)))
        elif e.encoding == "msgpack" and e.topic in READ:
            raw[e.topic].append((e.log_time, e.data))
    for key, samples in raw.items():
        if key not in viewed:
            for t, data in samples:
                try:
                    viewed[key].append((t, plain(codec.decode(data, READ[key].schema))))
                except codec.DecodeError:  # not what the topic carries: recorded, not reported
                    continue
    return viewed, alive


def from_recording(recording: Recording) -> Run:
    """A run from an MCAP recording. It ends where `rhino down` began (it stops the HLI first:
    the HLI's token vanishing for good); what comes after is the system stopping."""
    msgs, alive = _messages(recording)
    hli = [(t, up) for t, module, up in alive if module == "hli"]
    last = max((t for series in msgs.values() for t, _ in series), default=0.0)
    end = hli[-1][0] if hli and not hli[-1][1] else max([last, *(t for t, _, _ in alive)])
    msgs = {k: [(t, m) for t, m in series if t <= end] for k, series in msgs.items()}

    truth = [(m["t"], m["data"]) for _, m in msgs.get(topics.WORLD_TRUTH.key, []) if m["data"].get("pose")]
    truth.sort(key=lambda tm: tm[0])
    run = Run(name=recording.base.name, source=str(recording.base), recording=True, end=end)
    if truth:
        run.truth = np.array([(t, d["pose"][0], d["pose"][1]) for t, d in truth], dtype=float)
        run.distance = truth[-1][1].get("distance")
        counts = [int(d.get("collisions") or 0) for _, d in truth]
        run.collision_count = counts[-1] - counts[0]
        run.collisions = [
            (t, d["pose"][0], d["pose"][1])
            for (t, d), before, now in zip(truth[1:], counts[:-1], counts[1:])
            if now > before
        ]
        run.duration = truth[-1][0]
    poses = [m for _, m in msgs.get(topics.POSE.key, [])]
    if poses:
        rows = [(p["t"], p["x"], p["y"], p["ambiguity"], p["localized"]) for p in poses]
        run.estimate = np.array(sorted(rows), dtype=float)
    maps = msgs.get(topics.MAP.key)
    run.map = maps[-1][1] if maps else None
    run.door_moves = [m for _, m in msgs.get(topics.WORLD_EVENTS.key, []) if m["kind"] == "door-moved"]
    run.events = sorted(
        ({**m["data"], "t": m["t"], "kind": m["kind"]} for _, m in msgs.get(topics.SRC_TRACE.key, [])),
        key=lambda e: e["t"],
    )
    requests = msgs.get(topics.SRC_REQUESTS.key)
    run.requests = list(requests[-1][1]["requests"]) if requests else []
    _module_history(run, msgs.get(topics.MODULES.key, []), alive)
    if run.duration is None:
        run.duration = end
    run.truncated = list(recording.truncated)
    return run


def _module_history(
    run: Run, states: list[tuple[float, dict[str, Any]]], alive: list[tuple[float, str, bool]]
) -> None:
    """Down intervals from the HLI's states (a module it had seen up and then not) joined with
    those of the liveliness tokens (which also cover the HLI itself, and the others while it was
    away), and the restarts the HLI counted."""
    transitions: list[tuple[float, str, bool]] = []
    seen: dict[str, tuple[str, int]] = {}  # module -> (state, restarts) last seen
    been_up: set[str] = set()
    for t, msg in sorted(states, key=lambda s: s[0]):
        for name, info in msg["modules"].items():
            state, count = str(info.get("state")), int(info.get("restarts") or 0)
            before_state, before_count = seen.get(name, (state, count))
            if name in been_up and (state == "up") != (before_state == "up"):
                transitions.append((t, name, state == "up"))
            if count > before_count:
                run.restarts += [(t, name)] * (count - before_count)
            seen[name] = (state, count)
            if state == "up":
                been_up.add(name)
    tokens = [(t, m, up) for t, m, up in sorted(alive, key=lambda a: a[0]) if t < run.end]
    by_hli, by_token = _intervals(transitions, run.end), _intervals(tokens, run.end)
    run.down = {m: _merge(by_hli.get(m, []) + by_token.get(m, [])) for m in sorted({*by_hli, *by_token})}
    run.restart_count = len(run.restarts)


def _intervals(
    transitions: Iterable[tuple[float, str, bool]], end: float
) -> dict[str, list[tuple[float, float]]]:
    """(start, stop) per module from (t, module, up) transitions: a down lasts until the next
    up, or the end of the run. A module's first appearance is no recovery."""
    out: dict[str, list[tuple[float, float]]] = defaultdict(list)
    since: dict[str, float] = {}
    for t, module, up in sorted(transitions, key=lambda tr: tr[0]):
        if not up:
            since.setdefault(module, t)
        elif module in since:
            out[module].append((since.pop(module), t))
    for module, t in since.items():
        if t < end:
            out[module].append((t, end))
    return dict(out)


def _merge(spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    merged: list[tuple[float, float]] = []
    for a, b in sorted(spans):
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(b, merged[-1][1]))
        else:
            merged.append((a, b))
    return merged


# ---------------------------------------------------------------- the requests' phases
@dataclass
class RequestRow:
    """One request in the Gantt chart: its phases (start, stop, phase) and marks (t, kind, text)."""

    label: str  # "r1: red-letter → michael-desk"
    phases: list[tuple[float, float, str]] = field(default_factory=list)
    marks: list[tuple[float, str, str]] = field(default_factory=list)

    def add(self, start: float, stop: float, phase: str) -> None:
        if self.phases and self.phases[-1][2] == phase and self.phases[-1][1] == start:
            self.phases[-1] = (self.phases[-1][0], stop, phase)
        else:
            self.phases.append((start, stop, phase))


class _Courier:
    """Whom the robot serves, replayed from the SRC's trace: the first step of the latest
    schedule that is not done (PICKUP-r1, PUTDOWN-r1, ...), or the opportunity it took; its
    navigation says whether it drives to that step's place or hands over there."""

    def __init__(self) -> None:
        self.order: list[str] = []
        self.done: set[str] = set()
        self.taken: str | None = None
        self.driving = 0  # navigations started and not ended (a new one may start before the old ends)
        self.arrived = False  # the last navigation reached its goal, no hand-over since
        self.loaded: set[str] = set()

    def serving(self, ended: set[str]) -> tuple[str | None, str]:
        if self.taken is not None and self.taken not in ended:
            return self.taken, "PUTDOWN"
        for step in self.order:
            kind, _, rid = step.partition("-")
            if step not in self.done and rid not in ended:
                return rid, kind
        return None, ""

    def phase(self, rid: str, ended: set[str]) -> str:
        serving, kind = self.serving(ended)
        if rid == serving and self.driving:
            return "travelling"
        if rid == serving and self.arrived and kind in ("PICKUP", "PUTDOWN"):
            return "hand-over"
        return "on board" if rid in self.loaded else "waiting"

    def apply(self, ev: dict[str, Any]) -> None:
        kind, rid = ev["kind"], ev.get("request")
        if isinstance(ev.get("order"), list):
            self.order = [str(step) for step in ev["order"]]
        if kind == "nav-start":
            self.driving, self.arrived = self.driving + 1, False
        elif kind == "nav-end" and ev.get("status") == "succeeded":
            self.driving, self.arrived = 0, True  # one navigation drives the wheels: none is left
        elif kind == "nav-end":
            self.driving = max(self.driving - 1, 0)
        elif kind == "pickup":
            self.loaded.add(str(rid))
            self.done.add(f"PICKUP-{rid}")
            self.arrived = False
        elif kind == "deliver":
            self.loaded.discard(str(rid))
            self.done.add(f"PUTDOWN-{rid}")
            self.arrived = False
        elif kind == "opportunity-taken":
            self.taken = str(rid)
        elif kind == "failure" and rid == self.taken:
            self.taken = None


def request_rows(
    events: Sequence[dict[str, Any]], requests: Sequence[dict[str, Any]], end: float
) -> list[RequestRow]:
    """Each request's phases from its receipt to its end (its delivery, its last failure if it
    failed, its cancellation) and its marks, in the order the requests were received."""
    events = sorted(events, key=lambda ev: ev["t"])
    final = {str(r["id"]): r for r in requests}
    rows: dict[str, RequestRow] = {}
    ends: dict[str, float] = {}
    for ev in events:
        rid = None if ev.get("request") is None else str(ev["request"])
        if ev["kind"] == "request-received" and rid is not None and rid not in rows:
            r = {**ev, **final.get(rid, {})}
            rows[rid] = RequestRow(f"{rid}: {r.get('item')} \u2192 {r.get('to')}")
        mark = MARK_OF.get(ev["kind"])
        if mark is None or rid not in rows:
            continue
        rows[rid].marks.append((ev["t"], mark, str(ev.get("reason") or "")))
        if mark != "failure" or final.get(rid, {}).get("status") in ("failed", "rejected"):
            ends[rid] = ev["t"]
    courier, last = _Courier(), 0.0
    received: dict[str, float] = {}
    for ev in [*(ev for ev in events if ev["t"] < end), {"t": end, "kind": "end"}]:
        t = float(ev["t"])
        if t > last:
            ended = {rid for rid, e in ends.items() if e <= last}
            for rid, t0 in received.items():
                stop = min(t, ends.get(rid, math.inf))
                if stop > last:
                    rows[rid].add(max(last, t0), stop, courier.phase(rid, ended))
            last = t
        courier.apply(ev)
        if ev["kind"] == "request-received" and str(ev.get("request")) in rows:
            received.setdefault(str(ev["request"]), t)
    return list(rows.values())


# ---------------------------------------------------------------- drawing
LABEL_BOX = {"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.8}
MAP_MARKS = {  # SRC trace kind -> marker, colour, what the map calls it
    "pickup": ("^", "tab:green", "pick-up"),
    "deliver": ("v", "tab:purple", "delivery"),
    "failure": ("X", "tab:red", "failure"),
}
GANTT_MARKS = {"delivered": ("D", "tab:green"), "failure": ("X", "tab:red"), "cancelled": ("s", "grey")}
BAR = 0.6  # height of a Gantt bar (rows are 1 apart)
GAP_S = 3.0  # sim s without a sample after which a line breaks (its publisher was down)
FIG_WIDTH = 12.0  # in
MAP_MARGINS = (0.7, 0.3)  # in, left and right of the map
TIME_MARGINS = (2.6, 2.0)  # in, left (row labels) and right (legends) of the time panels
TOP, GAP, MAP_GAP = 0.9, 0.9, 1.4  # in: above the first panel, after a panel (axis label, next title)


def draw(run: Run) -> bytes:
    """The figure of every panel the run has data for, as PNG bytes. The panels are placed in
    inches (the map as wide as the figure, the time panels with room for row labels and legends,
    all on the sim-time axis of the whole run): a layout engine would cost more than the drawing."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    rows = request_rows(run.events, run.requests, run.end)
    modules = list(run.down) + sorted({m for _, m in run.restarts} - set(run.down))
    panels: list[tuple[tuple[float, float], float, Callable[[Axes], None]]] = [
        (TIME_MARGINS, 0.9 + 0.45 * max(len(rows), 1), lambda ax: _draw_requests(ax, rows, run.door_moves)),
        (TIME_MARGINS, 0.9 + 0.35 * max(len(modules), 1), lambda ax: _draw_modules(ax, run, modules)),
    ]
    if run.recording:
        x0, y0, x1, y1 = _bounds(run)
        map_height = (FIG_WIDTH - sum(MAP_MARGINS)) * (y1 - y0) / (x1 - x0)
        panels.insert(1, (TIME_MARGINS, 2.4, lambda ax: _draw_localization(ax, run)))
        panels.insert(0, (MAP_MARGINS, map_height, lambda ax: _draw_map(ax, run)))
    gaps = [MAP_GAP if run.recording and i == 0 else GAP for i in range(len(panels))]
    height = TOP + sum(h for _, h, _ in panels) + sum(gaps)
    fig = Figure(figsize=(FIG_WIDTH, height))
    FigureCanvasAgg(fig)
    top = height - TOP
    time_axes: list[Axes] = []
    for i, (((left, right), h, paint), gap) in enumerate(zip(panels, gaps)):
        box = (left / FIG_WIDTH, (top - h) / height, (FIG_WIDTH - left - right) / FIG_WIDTH, h / height)
        is_map = run.recording and i == 0
        ax = fig.add_axes(box, sharex=None if is_map or not time_axes else time_axes[0])
        paint(ax)
        if not is_map:
            ax.set_xlim(0.0, max(run.end, 1.0))
            ax.set_xlabel("sim time [s]")
            time_axes.append(ax)
        top -= h + gap
    fig.suptitle(f"{run.name}: run report", fontsize=14, y=1 - 0.25 / height)
    buffer = io.BytesIO()
    fig.savefig(buffer, format="png", dpi=DPI)
    return buffer.getvalue()


def _bounds(run: Run) -> tuple[float, float, float, float]:
    """The map's bounds (or the paths' extent when the recording has no map), with a margin."""
    if run.map is not None and run.map.get("bounds"):
        x0, y0, x1, y1 = run.map["bounds"]
    else:
        pts = np.vstack([run.truth[:, 1:3], run.estimate[:, 1:3], np.zeros((1, 2)), np.ones((1, 2))])
        (x0, y0), (x1, y1) = pts.min(axis=0), pts.max(axis=0)
    return float(x0) - 0.3, float(y0) - 0.3, float(x1) + 0.3, float(y1) + 0.3


def _rect(x0: float, y0: float, x1: float, y1: float) -> Rectangle:
    from matplotlib.patches import Rectangle

    return Rectangle((x0, y0), x1 - x0, y1 - y0)


def _centre(rect: Sequence[float]) -> tuple[float, float]:
    return (rect[0] + rect[2]) / 2, (rect[1] + rect[3]) / 2


def _label(
    ax: Axes,
    text: str,
    at: Sequence[float],
    offset: tuple[float, float],
    colour: str,
    size: float = 8,
    **kw: Any,
) -> None:
    """A small boxed label `offset` points from a mark, readable over walls and paths."""
    ax.annotate(
        text,
        (at[0], at[1]),
        xytext=offset,
        textcoords="offset points",
        fontsize=size,
        color=colour,
        bbox=LABEL_BOX,
        **kw,
    )


def _legend(ax: Axes, **kw: Any) -> None:
    """The legend of a time panel, right of it (the bars and marks fill the plot)."""
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8, frameon=False, **kw)


def _draw_map(ax: Axes, run: Run) -> None:
    from matplotlib.collections import PatchCollection

    m = run.map or {}
    regions = {r["name"]: r for r in m.get("regions", [])}
    walls = [_rect(*w) for w in m.get("walls", [])]
    ax.add_collection(PatchCollection(walls, facecolor="black", edgecolor="none"))
    doorways = [_rect(*r["rect"]) for r in regions.values() if r["kind"] == "doorway"]
    ax.add_collection(PatchCollection(doorways, facecolor="peru", edgecolor="none"))
    for r in regions.values():
        if r["kind"] in ("room", "hallway"):
            _label_room(ax, r, regions.get(f"doorway-{r['name']}"))
    places = {p for r in run.requests for p in (r.get("at"), r.get("to")) if p}
    for o in m.get("objects", []):
        if o.get("pose") and o.get("category") not in ("place", "person"):
            ax.plot(*o["pose"][:2], "s", color="silver", ms=5, zorder=1)
            if o["name"] in places:
                _label(ax, o["name"], o["pose"], (0, 5), "dimgrey", 7, ha="center", va="bottom")
    truth, est = _gapped(run.truth), _gapped(run.estimate)
    if len(truth):
        ax.plot(truth[:, 1], truth[:, 2], color="tab:blue", lw=2.4, alpha=0.6, label="true path")
        ax.plot(*truth[0, 1:3], "o", color="tab:blue", ms=7, label="start")
    if len(est):
        ax.plot(est[:, 1], est[:, 2], "--", color="tab:orange", lw=1.0, label="estimated path")
    _draw_door_moves(ax, run, regions)
    for kind, (marker, colour, what) in MAP_MARKS.items():
        at = [(e, run.true_position(e["t"])) for e in run.events if e["kind"] == kind and e.get("request")]
        for i, (e, p) in enumerate(at):
            if p is not None:
                ax.plot(*p, marker, color=colour, ms=10, label=None if i else what, zorder=5)
                reason = f" ({e['reason']})" if e.get("reason") else ""
                _label(ax, f"{e['request']} {what}{reason}", p, (7, 5), colour)
    if run.collisions:
        xs, ys = [c[1] for c in run.collisions], [c[2] for c in run.collisions]
        ax.plot(xs, ys, "*", color="red", ms=14, ls="none", label="collision", zorder=6)
    if run.map is None:
        ax.text(0.5, 0.97, "no map in the recording", transform=ax.transAxes, ha="center", va="top")
    x0, y0, x1, y1 = _bounds(run)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title("(a) paths, doors that moved, hand-overs and collisions", loc="left")
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncols=8, fontsize=9, frameon=False)


def _label_room(ax: Axes, region: dict[str, Any], doorway: dict[str, Any] | None) -> None:
    """A room's name at its side away from its door (the door's side is where the paths run)."""
    x0, y0, x1, y1 = region["rect"]
    x, y = _centre(region["rect"])
    if doorway is not None:
        y = y0 + 0.5 if _centre(doorway["rect"])[1] > y else y1 - 0.5
    room = region["kind"] == "room"
    ax.text(
        x,
        y,
        region["name"],
        ha="center",
        va="center",
        color="dimgrey",
        fontsize=10 if room else 9,
        fontweight="bold" if room else "normal",
        style="normal" if room else "italic",
    )


def _draw_door_moves(ax: Axes, run: Run, regions: dict[str, dict[str, Any]]) -> None:
    """Each door the world moved, once, labelled with what it became when (on the hallway side)."""
    by_door: dict[str, list[dict[str, Any]]] = defaultdict(list)
    for ev in run.door_moves:
        by_door[str(ev["data"].get("door"))].append(ev)
    hinges = {d["name"]: d.get("hinge") for d in (run.map or {}).get("doors", [])}
    for i, (door, moves) in enumerate(sorted(by_door.items())):
        way, room = regions.get(f"doorway-{door}"), regions.get(door)
        at = _centre(way["rect"]) if way is not None else hinges.get(door)
        if not at:
            continue
        up = room is None or _centre(room["rect"])[1] < at[1]
        ax.plot(*at, "D", color="saddlebrown", ms=8, label=None if i else "door moved", zorder=5)
        text = f"{door}: " + ", ".join(f"{mv['data'].get('state')} {mv['t']:.0f} s" for mv in moves)
        _label(ax, text, at, (0, 12 if up else -12), "saddlebrown", ha="center", va="bottom" if up else "top")


def _rows(ax: Axes, labels: list[str], empty: str) -> None:
    """Row labels of a Gantt panel, the first row at the top (or a word saying why it is empty)."""
    ax.set_yticks(range(len(labels)), labels)
    ax.set_ylim(len(labels) - 0.3 if labels else 0.7, -0.7)
    if not labels:
        ax.text(0.5, 0.5, empty, transform=ax.transAxes, ha="center", va="center")
    ax.grid(axis="x", alpha=0.3)


def _gapped(series: np.ndarray, gap: float = GAP_S) -> np.ndarray:
    """`series` (time in its first column) with a row of NaN wherever no sample came for `gap`
    s (the module was down): a line breaks there instead of bridging the gap."""
    if len(series) < 2:
        return series
    breaks = np.flatnonzero(np.diff(series[:, 0]) > gap) + 1
    return np.insert(series, breaks, np.nan, axis=0)


def _draw_requests(ax: Axes, rows: list[RequestRow], door_moves: list[dict[str, Any]]) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    for ev in door_moves:  # when a door moved: often why a request failed or waited
        ax.axvline(ev["t"], color="saddlebrown", ls=":", lw=1.2)
        ax.annotate(
            f"{ev['data'].get('door')} {ev['data'].get('state')}",
            (ev["t"], 0.0),
            xycoords=("data", "axes fraction"),
            xytext=(3, 3),
            textcoords="offset points",
            fontsize=7,
            color="saddlebrown",
        )
    for y, row in enumerate(rows):
        for phase, colour in PHASE_COLOURS.items():
            spans = [(a, b - a) for a, b, p in row.phases if p == phase]
            ax.broken_barh(spans, (y - BAR / 2, BAR), facecolors=colour)
        for t, kind, text in row.marks:
            marker, colour = GANTT_MARKS[kind]
            ax.plot(t, y, marker, color=colour, ms=9, mec="black", zorder=4)
            if text:
                _label(ax, text, (t, y), (6, -12), colour)
    _rows(ax, [row.label for row in rows], "no requests")
    ax.set_title("(b) requests: what the robot did for each", loc="left")
    handles: list[Artist] = [Patch(facecolor=c, label=p) for p, c in PHASE_COLOURS.items()]
    handles += [
        Line2D([], [], marker=m, color=c, mec="black", ls="none", label=k)
        for k, (m, c) in GANTT_MARKS.items()
    ]
    if door_moves:
        handles.append(Line2D([], [], color="saddlebrown", ls=":", label="door moved"))
    _legend(ax, handles=handles)


def _draw_localization(ax: Axes, run: Run) -> None:
    from matplotlib.ticker import MaxNLocator

    err, est = _gapped(run.loc_error()), run.estimate
    ax.plot(err[:, 0], err[:, 1], color="tab:red", lw=1.2, label="position error")
    lost = [(a, b - a) for a, b, ok in zip(est[:-1, 0], est[1:, 0], est[:-1, 4]) if not ok]
    if lost:
        ax.broken_barh(
            lost, (0, 1), transform=ax.get_xaxis_transform(), facecolors="gainsboro", label="not localized"
        )
    ax.set_ylabel("error [m]")
    ax.set_ylim(bottom=0.0)
    ax.grid(alpha=0.3)
    ax.set_title("(c) localization: estimate against ground truth", loc="left")
    if not len(err):
        ax.text(
            0.5,
            0.5,
            "no pose estimates with ground truth in the recording",
            transform=ax.transAxes,
            ha="center",
            va="center",
        )
    amb = ax.twinx()
    ambiguity = _gapped(est[:, [0, 3]])
    amb.step(ambiguity[:, 0], ambiguity[:, 1], where="post", color="tab:purple", lw=1.0, label="ambiguity")
    amb.set_ylabel("ambiguity [hypotheses]")
    amb.set_ylim(0, max(float(est[:, 3].max(initial=0.0)), 1.0) + 1)
    amb.yaxis.set_major_locator(MaxNLocator(integer=True))
    (h1, l1), (h2, l2) = ax.get_legend_handles_labels(), amb.get_legend_handles_labels()
    ax.legend(h1 + h2, l1 + l2, loc="upper left", bbox_to_anchor=(1.06, 1.0), fontsize=8, frameon=False)


def _draw_modules(ax: Axes, run: Run, modules: list[str]) -> None:
    for y, module in enumerate(modules):
        spans = [(a, b - a) for a, b in run.down.get(module, [])]
        ax.broken_barh(
            spans, (y - BAR / 2, BAR), facecolors="tab:red", alpha=0.7, label=None if y else "down"
        )
    restarts = [(t, modules.index(m)) for t, m in run.restarts]
    if restarts:
        ax.plot(*zip(*restarts), "o", color="black", ms=6, ls="none", label="restart", zorder=4)
    _rows(ax, modules, "no module went down or was restarted")
    ax.set_title(f"(d) modules: down and restarted ({run.restart_count} restarts)", loc="left")
    if modules:
        _legend(ax)


# ---------------------------------------------------------------- the page
def page(run: Run, summary: ReportSummary, png: bytes) -> str:
    """The HTML: the summary table, the notes, the requests and the figure, in one file."""
    e = html.escape
    notes = [
        f"<p class=warn>{e(problem)}: the report shows what was readable.</p>" for problem in run.truncated
    ]
    if not run.recording:
        notes.append(f"<p class=note>This report is of a run result (JSON). {RECORDING_ADDS}</p>")
    table = "".join(f"<tr><th>{e(k)}</th><td>{e(v)}</td></tr>" for k, v in summary.rows())
    captions = [c for panel, c in CAPTIONS.items() if run.recording or panel in "bd"]
    cols = ("id", "item", "at", "to", "status", "picked_up_at", "delivered_at", "reason")
    reqs = "".join(
        "<tr>" + "".join(f"<td>{e(_cell(r.get(c)))}</td>" for c in cols) + "</tr>" for r in run.requests
    )
    return f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8"><title>rhino report: {e(run.name)}</title>
<style>
body {{ font-family: sans-serif; margin: 2em; max-width: 1250px; }}
table {{ border-collapse: collapse; margin-bottom: 1.5em; }}
th, td {{ border: 1px solid #ccc; padding: 0.25em 0.7em; text-align: left; }}
.warn {{ color: #a00; font-weight: bold; }} .note {{ color: #555; }}
img {{ max-width: 100%; }}
</style></head><body>
<h1>Run report: {e(run.name)}</h1>
<p>source: <code>{e(run.source)}</code></p>
{"".join(notes)}
<table>{table}</table>
<h2>Requests</h2>
<table><tr>{"".join(f"<th>{c}</th>" for c in cols)}</tr>{reqs}</table>
<h2>Figure</h2>
<img alt="the run report's figure" src="data:image/png;base64,{base64.b64encode(png).decode("ascii")}">
<p class=note>Sim time in seconds. {" ".join(e(c) for c in captions)}</p>
</body></html>
"""


def _cell(value: Any) -> str:
    if value is None:
        return ""
    return f"{value:.1f}" if isinstance(value, float) else str(value)


def render(run: Run, out: Path, png: Path | None = None) -> ReportSummary:
    """Write the report of `run` to `out` (and its figure to `png`)."""
    figure = draw(run)
    summary = run.summary()
    try:
        out.write_text(page(run, summary, figure), encoding="utf-8")
        if png is not None:
            png.write_bytes(figure)
    except OSError as exc:
        raise ReportError(f"{exc.filename}: cannot write it ({exc.strerror})") from None
    return summary


def build_report(source: Path, out: Path, png: Path | None = None, name: str | None = None) -> ReportSummary:
    """The report of the recording or result JSON `source`, written to `out` (HTML) and, if
    given, its figure to `png`; `name` titles it (a recording does not know its scenario).
    Raises ReportError for a source that is neither, or an output that cannot be written."""
    run = load(source)
    run.name = name or run.name
    return render(run, out, png)


def report_result(result: dict[str, Any], out: Path, png: Path | None = None) -> ReportSummary:
    """The report of a result `rhino run` holds in memory (no recording was made)."""
    return render(from_result(result, "rhino run result"), out, png)
