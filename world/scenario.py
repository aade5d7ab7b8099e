"""Scenario files (shared/SCENARIOS.md): set up the world, feed requests and events, say when to end.

`load_scenario(path)` / `parse_scenario(text, source)` turn a file into a frozen `Scenario`.
Every mistake — unknown key, bad value, a room, furniture, person or item name the map or the
file does not define, a start pose inside an obstacle — is a `ScenarioError` naming the key and
the YAML line, raised before anything starts. Units inside: metres, radians, sim seconds;
the file uses degrees and "HH:MM" times of day relative to the scenario `clock`.
"""

from __future__ import annotations

import math
import re
from dataclasses import asdict, dataclass, field
from pathlib import Path

from maps import b21
from maps.satd import MapError, SatdMap
from world.geometry import VISITOR_RADIUS, obstacle_at
from world.yamlnodes import DAY, Node, ScenarioError, compose, format_clock

__all__ = [
    "ScenarioError",
    "Scenario",
    "RobotSetup",
    "PersonSetup",
    "ItemSetup",
    "EndCondition",
    "Event",
    "AtTime",
    "RobotIn",
    "RobotNear",
    "OnEvent",
    "Trigger",
    "DoorAction",
    "KidnapAction",
    "MoveItemAction",
    "BatteryAction",
    "MailAction",
    "RequestAction",
    "TourAction",
    "KillAction",
    "VisitorSetup",
    "Action",
    "EXTERNAL_ACTIONS",
    "load_scenario",
    "parse_scenario",
]

ITEM_KINDS = ("letter", "book")
MAX_VISITORS = 100  # in the building at once
END_WHEN = ("idle", "time")
NAME_RE = re.compile(r"^[a-z_][a-z0-9_-]*$")


# ---------------------------------------------------------------- parts
@dataclass(frozen=True)
class RobotSetup:
    pose: tuple[float, float, float]  # x, y, heading (rad)
    at: str | None = None  # the name the pose came from, if any
    battery: float = 1.0


@dataclass(frozen=True)
class PersonSetup:
    """A person of the map with overrides, or a visitor (`visitor=True`) at some desk."""

    name: str
    desk: str
    present: bool = True
    response: float = 5.0
    away: tuple[tuple[int, int], ...] = ()  # [start, end) as seconds after midnight
    visitor: bool = False

    def present_at(self, clock_seconds: float) -> bool:
        """Present at this time of day (intervals may wrap past midnight)."""
        if not self.present:
            return False
        c = clock_seconds % DAY
        for start, end in self.away:
            inside = start <= c < end if start <= end else (c >= start or c < end)
            if inside:
                return False
        return True


@dataclass(frozen=True)
class ItemSetup:
    id: str
    kind: str  # letter | book
    color: str  # one of b21.BUTTONS
    at: str  # furniture name, or "robot" (in the container from the start)


@dataclass(frozen=True)
class VisitorSetup:
    """Museum visitors (`visitors:`; world/visitors.py): how many are in the building by time of
    day, the share the robot attracts, and where they come in and go out."""

    schedule: tuple[tuple[int, int], ...]  # (seconds after midnight, count), times increasing
    attracted: float = 0.3  # share of the visitors drawn to the robot
    seed_offset: int = 0  # added to the scenario seed for the visitors' own random stream
    entrance: str = "entrance"  # a place of the map
    entrance_pose: tuple[float, float] = (0.0, 0.0)

    def count_at(self, clock_seconds: float) -> int:
        """The visitors wanted at this time of day: piecewise constant, the latest entry at or
        before it; before the day's first entry the last one still holds (the schedule repeats
        every day: write ["00:00", 0] for an empty museum at night)."""
        c = clock_seconds % DAY
        count = self.schedule[-1][1]
        for start, n in self.schedule:
            if start <= c:
                count = n
        return count


@dataclass(frozen=True)
class EndCondition:
    max_time: float = 3600.0
    when: str = "idle"  # idle | time


@dataclass(frozen=True)
class AtTime:
    t: float  # sim seconds


@dataclass(frozen=True)
class RobotIn:
    room: str  # a room name or "hallway"; doorways count as their room


@dataclass(frozen=True)
class RobotNear:
    name: str
    x: float
    y: float
    radius: float = 1.0


@dataclass(frozen=True)
class OnEvent:
    kind: str  # an SRC trace event kind, reported through World.notify_event


Trigger = AtTime | RobotIn | RobotNear | OnEvent


@dataclass(frozen=True)
class DoorAction:
    door: str
    angle: float  # rad target


@dataclass(frozen=True)
class KidnapAction:
    rotate: float = 0.0  # rad added to the true heading
    move: tuple[float, float] = (0.0, 0.0)  # metres added to the true position (world frame)


@dataclass(frozen=True)
class MoveItemAction:
    item: str
    to: str  # furniture


@dataclass(frozen=True)
class BatteryAction:
    level: float


@dataclass(frozen=True)
class MailAction:
    sender: str
    body: str
    subject: str = ""
    to: str = ""
    reply: bool = False  # an answer to the robot's last mail to the sender (In-Reply-To, quoted)


@dataclass(frozen=True)
class RequestAction:
    item: str
    to: str
    sender: str | None = None
    before: str | None = None  # "HH:MM:SS" time of day
    deadline: float | None = None  # the same as sim seconds


@dataclass(frozen=True)
class KillAction:
    module: str


@dataclass(frozen=True)
class TourAction:
    """A visitor asks the tour guide for a tour (book §6.2): about a topic, or any; to a time
    budget in sim s, or the guide's default. `exhibits`: a static tour of these, in this order
    (the baseline of Fig. 6.10); `rehearsal`: driven without the talks (a training tour)."""

    topic: str | None = None
    budget_s: float | None = None
    exhibits: tuple[str, ...] | None = None
    rehearsal: bool = False


Action = (
    DoorAction
    | KidnapAction
    | MoveItemAction
    | BatteryAction
    | MailAction
    | RequestAction
    | KillAction
    | TourAction
)
ACTION_KEYS = {
    "door": DoorAction,
    "kidnap": KidnapAction,
    "move_item": MoveItemAction,
    "battery": BatteryAction,
    "mail": MailAction,
    "request": RequestAction,
    "kill": KillAction,
    "tour": TourAction,
}
# routed by the caller, not done by the world
EXTERNAL_ACTIONS = (MailAction, RequestAction, KillAction, TourAction)


@dataclass(frozen=True)
class Event:
    index: int  # position in the file's event list
    line: int
    trigger: Trigger
    action: Action

    @property
    def kind(self) -> str:
        return next(k for k, cls in ACTION_KEYS.items() if isinstance(self.action, cls))

    @property
    def external(self) -> bool:
        return isinstance(self.action, EXTERNAL_ACTIONS)

    def as_dict(self) -> dict[str, object]:
        """JSON-ready: kind, file position, the trigger and the action's fields (angles in radians)."""
        trigger = {"type": type(self.trigger).__name__, **asdict(self.trigger)}
        return {
            "kind": self.kind,
            "index": self.index,
            "line": self.line,
            "trigger": trigger,
            **asdict(self.action),
        }


@dataclass(frozen=True)
class Scenario:
    name: str
    robot: RobotSetup
    map: str = "a-wing"
    speed: float = 10.0
    clock: str = "12:00:00"
    clock_seconds: int = 12 * 3600
    seed: int = 0
    description: str = ""
    doors: dict[str, float] = field(default_factory=dict)  # door -> initial angle (rad); others open
    people: tuple[PersonSetup, ...] = ()
    items: tuple[ItemSetup, ...] = ()
    events: tuple[Event, ...] = ()
    end: EndCondition = EndCondition()
    source: str = "<scenario>"
    visitors: VisitorSetup | None = None  # museum visitors (only the world knows of them)

    def clock_of_day(self, t: float) -> str:
        return format_clock(self.clock_seconds + t)

    def sim_time(self, clock_seconds: int) -> float:
        """The first sim time >= 0 at which the clock shows `clock_seconds` after midnight."""
        return _sim_time(clock_seconds, self.clock_seconds)


def _sim_time(clock_seconds: int, clock_at_zero: int) -> float:
    return float((clock_seconds - clock_at_zero) % DAY)


# ---------------------------------------------------------------- entry points
def load_scenario(path: str | Path, satd: SatdMap | None = None) -> Scenario:
    """Read and validate a scenario file; the map is loaded from its `map:` key unless given."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(p), 1, "(file)", f"cannot read: {exc}") from exc
    return parse_scenario(text, str(p), satd)


def parse_scenario(text: str, source: str = "<scenario>", satd: SatdMap | None = None) -> Scenario:
    """Validate scenario text against the SATD map (loaded from `map:` when `satd` is None)."""
    root = compose(text, source)
    top = root.mapping(
        (
            "name",
            "description",
            "map",
            "speed",
            "clock",
            "seed",
            "robot",
            "doors",
            "people",
            "items",
            "events",
            "end",
            "visitors",
        ),
        required=("name",),
    )
    name = top["name"].string()
    map_name = "a-wing"
    if "map" in top:
        map_name = top["map"].string()
        if not NAME_RE.match(map_name):
            raise top["map"].error(f"must be a map name like a-wing, got {map_name!r}")
    if satd is None:
        try:
            satd = SatdMap.load(map_name)
        except MapError as exc:
            raise top["map"].error(str(exc)) if "map" in top else root.error(str(exc)) from exc
    elif satd.name != map_name:
        raise (top["map"] if "map" in top else top["name"]).error(
            f"scenario is for map {map_name!r} but the world runs map {satd.name!r}"
        )
    clock_s = top["clock"].clock() if "clock" in top else 12 * 3600
    ctx = _Context(satd, clock_s)
    people = _people(top["people"], ctx) if "people" in top else ()
    ctx.people = {p.name for p in people} | set(satd.people)
    items = _items(top["items"], ctx) if "items" in top else ()
    ctx.items = {i.id for i in items}
    return Scenario(
        name=name,
        description=top["description"].string() if "description" in top else "",
        map=map_name,
        speed=top["speed"].number(0.0, 1000.0, lo_open=True) if "speed" in top else 10.0,
        clock=format_clock(clock_s),
        clock_seconds=clock_s,
        seed=top["seed"].integer(0, 2**63 - 1) if "seed" in top else 0,
        robot=_robot(top.get("robot"), satd),
        doors=_doors(top["doors"], satd) if "doors" in top else {},
        people=people,
        items=items,
        events=tuple(_event(i, n, ctx) for i, n in enumerate(top["events"].sequence()))
        if "events" in top
        else (),
        end=_end(top["end"]) if "end" in top else EndCondition(),
        source=source,
        visitors=_visitors(top["visitors"], satd) if "visitors" in top else None,
    )


class _Context:
    """What name checks need: the map, the clock and the names the file itself defines."""

    def __init__(self, satd: SatdMap, clock_s: int) -> None:
        self.satd, self.clock_s = satd, clock_s
        self.people: set[str] = set()
        self.items: set[str] = set()
        self.desks: dict[str, str] = {p.name: p.desk for p in satd.people.values()}

    def sim_time(self, clock_seconds: int) -> float:
        return _sim_time(clock_seconds, self.clock_s)


# ---------------------------------------------------------------- sections
def _robot(node: Node | None, satd: SatdMap) -> RobotSetup:
    default = satd.places["parking"].pose if "parking" in satd.places else satd.robot_start
    if node is None:
        return RobotSetup(default)
    m = node.mapping(("at", "pose", "battery"))
    at, where, pose = None, node, default
    if "at" in m:
        where = m["at"]
        at = where.string()
        try:
            pose = satd.resolve_pose(at)
        except MapError as exc:
            raise where.error(str(exc)) from exc
        if "pose" not in m:
            pose = _free_near(satd, pose, satd.room_of(pose[0], pose[1]))
    if "pose" in m:  # the exact pose wins; `at` then only has to agree with it
        where = m["pose"]
        x, y, deg = where.numbers(3)
        if at is not None and not _agrees(satd, at, pose, x, y):
            raise where.error(f"pose ({x:g}, {y:g}) is not at {at}")
        pose = (x, y, math.radians(deg))
    blocker = obstacle_at(satd, pose[0], pose[1], b21.RADIUS)
    if blocker:
        raise where.error(f"start pose ({pose[0]:.2f}, {pose[1]:.2f}) is not free: it overlaps {blocker}")
    battery = m["battery"].number(0.0, 1.0) if "battery" in m else 1.0
    return RobotSetup((float(pose[0]), float(pose[1]), float(pose[2])), at, battery)


def _free_near(
    satd: SatdMap, pose: tuple[float, float, float], room: str | None
) -> tuple[float, float, float]:
    """The free robot position in the same region nearest to `pose` (a room centre may hold a table)."""
    x, y, th = pose
    margin = b21.RADIUS + 0.1
    if obstacle_at(satd, x, y, margin) is None:
        return pose
    cells = sorted(
        ((i * 0.1, j * 0.1) for i in range(-30, 31) for j in range(-30, 31)), key=lambda c: math.hypot(*c)
    )
    for dx, dy in cells:
        if satd.room_of(x + dx, y + dy) == room and obstacle_at(satd, x + dx, y + dy, margin) is None:
            return (x + dx, y + dy, th)
    return pose


def _agrees(satd: SatdMap, at: str, resolved: tuple[float, float, float], x: float, y: float) -> bool:
    """A pose is `at` a room when inside it, at anything else when within 2 m of its pose."""
    if at in satd.rooms:
        return satd.room_of(x, y) == at
    return math.hypot(x - resolved[0], y - resolved[1]) <= 2.0


def _door_angle(node: Node) -> float:
    raw = node.raw()
    if raw in ("open", "closed"):
        return math.pi / 2 if raw == "open" else 0.0
    value = node.scalar()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise node.error(f"must be open, closed or an angle in degrees, got {raw!r}")
    return math.radians(node.number(0.0, 90.0))


def _doors(node: Node, satd: SatdMap) -> dict[str, float]:
    out = {}
    for key, child in node.dict_items():
        if key not in satd.doors:
            raise child.error(f"unknown door (expected one of: {', '.join(satd.doors)})")
        out[key] = _door_angle(child)
    return out


def _people(node: Node, ctx: _Context) -> tuple[PersonSetup, ...]:
    out: list[PersonSetup] = []
    for item in node.sequence():
        m = item.mapping(("name", "desk", "present", "response", "away"), required=("name",))
        name = m["name"].string()
        if any(p.name == name for p in out):
            raise m["name"].error(f"person {name!r} listed twice")
        visitor = name not in ctx.satd.people
        if "desk" in m:
            desk = m["desk"].choice(ctx.satd.furniture, "furniture")
        elif visitor:
            raise m["name"].error(f"unknown person {name!r} (a visitor needs desk: FURNITURE)")
        else:
            desk = ctx.satd.people[name].desk
        away = []
        if "away" in m:
            for interval in m["away"].sequence():
                pair = interval.sequence()
                if len(pair) != 2:
                    raise interval.error('must be a pair ["HH:MM", "HH:MM"]')
                away.append((pair[0].clock(), pair[1].clock()))
        out.append(
            PersonSetup(
                name=name,
                desk=desk,
                present=m["present"].boolean() if "present" in m else True,
                response=m["response"].number(0.0) if "response" in m else 5.0,
                away=tuple(away),
                visitor=visitor,
            )
        )
        ctx.desks[name] = desk
    return tuple(out)


def _items(node: Node, ctx: _Context) -> tuple[ItemSetup, ...]:
    out: list[ItemSetup] = []
    for entry in node.sequence():
        m = entry.mapping(("id", "kind", "color", "at"), required=("id", "kind", "color", "at"))
        item_id = m["id"].string()
        if any(i.id == item_id for i in out):
            raise m["id"].error(f"item id {item_id!r} used twice")
        at = m["at"].raw()
        if at != "robot":
            at = m["at"].choice(ctx.satd.furniture, "furniture")
        out.append(
            ItemSetup(
                item_id, m["kind"].choice(ITEM_KINDS, "kind"), m["color"].choice(b21.BUTTONS, "colour"), at
            )
        )
    return tuple(out)


def _visitors(node: Node, satd: SatdMap) -> VisitorSetup:
    m = node.mapping(("seed_offset", "attracted", "schedule", "entrance"), required=("schedule",))
    if not satd.exhibits:
        raise node.error(f"visitors walk between exhibits: map {satd.name} has none")
    where = m.get("entrance", node)
    entrance = m["entrance"].string() if "entrance" in m else "entrance"
    if entrance not in satd.places:
        raise where.error(
            f"visitors enter and leave at a place: map {satd.name} has no place {entrance!r}"
            f" (places: {', '.join(satd.places)})"
        )
    ex, ey, _ = satd.places[entrance].pose
    blocker = obstacle_at(satd, ex, ey, VISITOR_RADIUS)
    if blocker:
        raise where.error(f"the entrance {entrance!r} is not free: it overlaps {blocker}")
    entries = m["schedule"].sequence()
    if not entries:
        raise m["schedule"].error('needs at least one ["HH:MM", COUNT] entry')
    schedule: list[tuple[int, int]] = []
    for entry in entries:
        pair = entry.sequence()
        if len(pair) != 2:
            raise entry.error('must be a pair ["HH:MM", COUNT]')
        start = pair[0].clock()
        if schedule and start <= schedule[-1][0]:
            before = format_clock(schedule[-1][0])[:5]
            raise pair[0].error(f"times must increase: {format_clock(start)[:5]} is not after {before}")
        schedule.append((start, pair[1].integer(0, MAX_VISITORS)))
    return VisitorSetup(
        schedule=tuple(schedule),
        attracted=m["attracted"].number(0.0, 1.0) if "attracted" in m else 0.3,
        seed_offset=m["seed_offset"].integer(0, 2**31 - 1) if "seed_offset" in m else 0,
        entrance=entrance,
        entrance_pose=(float(ex), float(ey)),
    )


def _end(node: Node) -> EndCondition:
    m = node.mapping(("max_time", "when"))
    return EndCondition(
        max_time=m["max_time"].number(0.0, lo_open=True) if "max_time" in m else 3600.0,
        when=m["when"].choice(END_WHEN, "end condition") if "when" in m else "idle",
    )


# ---------------------------------------------------------------- events
def _event(index: int, node: Node, ctx: _Context) -> Event:
    m = node.mapping(("at", "when", "state", *ACTION_KEYS))
    triggers = [k for k in ("at", "when") if k in m]
    if len(triggers) != 1:
        raise node.error("an event needs exactly one of at: or when:")
    actions = [k for k in ACTION_KEYS if k in m]
    if len(actions) != 1:
        raise node.error(f"an event needs exactly one action of: {', '.join(ACTION_KEYS)}")
    if "state" in m and actions[0] != "door":
        raise m["state"].error("state: belongs to a door: event")
    trigger = _at(m["at"], ctx) if "at" in m else _when(m["when"], ctx)
    return Event(index, node.line, trigger, _action(actions[0], m, node, ctx))


def _at(node: Node, ctx: _Context) -> AtTime:
    if node.is_clock():
        return AtTime(ctx.sim_time(node.clock()))
    value = node.scalar()
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise node.error(f'must be sim seconds or a time of day "HH:MM", got {node.raw()!r}')
    return AtTime(node.number(0.0))


def _when(node: Node, ctx: _Context) -> Trigger:
    m = node.mapping(("robot_in", "robot_near", "event"))
    if len(m) != 1:
        raise node.error("when: needs exactly one of robot_in, robot_near, event")
    ((key, child),) = m.items()
    if key == "robot_in":
        return RobotIn(child.choice([*ctx.satd.rooms, ctx.satd.hallway.name], "room"))
    if key == "robot_near":
        name = child.string()
        x, y, _ = _resolve(child, name, ctx)
        return RobotNear(name, x, y)
    kind = child.string()
    if not re.match(r"^[a-z][a-z0-9-]*$", kind):
        raise child.error(f"must be an event kind like door-detected, got {kind!r}")
    return OnEvent(kind)


def _resolve(node: Node, name: str, ctx: _Context) -> tuple[float, float, float]:
    if name in ctx.desks and name not in ctx.satd.people:
        name = ctx.desks[name]  # a visitor: near their desk
    try:
        return ctx.satd.resolve_pose(name)
    except MapError as exc:
        raise node.error(str(exc)) from exc


def _action(key: str, m: dict[str, Node], event: Node, ctx: _Context) -> Action:
    node = m[key]
    if key == "door":
        door = node.choice(ctx.satd.doors, "door")
        if "state" not in m:
            raise event.error("a door: event needs state: open | closed | degrees")
        return DoorAction(door, _door_angle(m["state"]))
    if key == "kidnap":
        k = node.mapping(("rotate", "move"))
        if not k:
            raise node.error("kidnap needs rotate: DEG and/or move: [DX, DY]")
        rotate = math.radians(k["rotate"].number(-360.0, 360.0)) if "rotate" in k else 0.0
        move = tuple(k["move"].numbers(2)) if "move" in k else (0.0, 0.0)
        return KidnapAction(rotate, (move[0], move[1]))
    if key == "move_item":
        k = node.mapping(("id", "to"), required=("id", "to"))
        return MoveItemAction(
            k["id"].choice(sorted(ctx.items), "item"), k["to"].choice(ctx.satd.furniture, "furniture")
        )
    if key == "battery":
        return BatteryAction(node.number(0.0, 1.0))
    if key == "mail":
        k = node.mapping(("from", "to", "subject", "body", "reply"), required=("from", "body"))
        return MailAction(
            sender=_address(k["from"], ctx),
            body=k["body"].string(),
            subject=k["subject"].raw() if "subject" in k else "",
            to=_address(k["to"], ctx) if "to" in k else ctx.satd.robot_mail,
            reply=k["reply"].boolean() if "reply" in k else False,
        )
    if key == "request":
        k = node.mapping(("item", "to", "before", "from"), required=("item", "to"))
        to = k["to"].string()
        _resolve(k["to"], to, ctx)
        before = deadline = None
        if "before" in k:
            clock_s = k["before"].clock()
            before, deadline = format_clock(clock_s), ctx.sim_time(clock_s)
        sender = _person_or_address(k["from"], ctx) if "from" in k else None
        return RequestAction(k["item"].choice(sorted(ctx.items), "item"), to, sender, before, deadline)
    if key == "tour":
        k = node.mapping(("topic", "budget_s", "exhibits", "rehearsal"))
        topics = sorted({e.topic for e in ctx.satd.exhibits.values()})
        if not topics:
            raise node.error(f"a tour needs a map with exhibits (map {ctx.satd.name} has none)")
        topic = k["topic"].choice(topics, "topic") if "topic" in k else None
        budget = k["budget_s"].number(30.0, 3600.0) if "budget_s" in k else None
        exhibits = None
        if "exhibits" in k:
            names = sorted(ctx.satd.exhibits)
            exhibits = tuple(item.choice(names, "exhibit") for item in k["exhibits"].sequence())
            if not exhibits:
                raise k["exhibits"].error("a static tour needs at least one exhibit")
        rehearsal = k["rehearsal"].boolean() if "rehearsal" in k else False
        return TourAction(topic, budget, exhibits, rehearsal)
    module = node.string()
    if not re.match(r"^[a-z_][a-z0-9_]*$", module):
        raise node.error(f"must be a module name like colli, got {module!r}")
    return KillAction(module)


def _address(node: Node, ctx: _Context) -> str:
    """A mail address; a bare person name becomes <name>@<mail domain>."""
    text = node.string()
    if "@" in text:
        return text
    if text in ctx.people:
        return f"{text}@{ctx.satd.mail_domain}"
    raise node.error(f"must be a mail address or a person's name, got {text!r}")


def _person_or_address(node: Node, ctx: _Context) -> str:
    text = node.string()
    if "@" not in text and text not in ctx.people:
        raise node.error(f"unknown person {text!r}")
    return text
