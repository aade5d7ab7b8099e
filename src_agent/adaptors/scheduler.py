"""The schedule generator of the courier's plan adaptor P-2 (book §6.1.3).

It orders the at-location steps of the active deliveries (pick-ups and put-downs) the way the
book's scheduler does: first sort them around the hallway — a sweep along the hallway in the
cheaper direction from where the robot is — then repair the sequence by taking out a step that
violates a constraint and reinserting it where it costs least. Constraints: a pick-up before
its put-down; never two letters of the same colour on board at once (the robot tells letters
apart by colour only); never two requests of an `exclusive` pair on board at once (added by
prediction-based schedule debugging for letters whose colour is not known yet, see ppsd.py);
deadlines, checked against estimated arrival times; `urgent` requests (made so by schedule
debugging when it predicts a deadline missed) delivered before any other step is done.
Plain functions over plain data: the projector and the tests call them directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from src_agent.knowledge import MapKnowledge

SPEED = 0.5  # m/s: average travel speed for time estimates
HANDLING = 25.0  # s per pick-up or put-down (speech act, response, button)
CLOSED_PENALTY = 200.0  # m: a step behind a door believed closed goes late in the tour


@dataclass(frozen=True)
class Step:
    name: str  # e.g. PICKUP-r1, PUTDOWN-r1, CHECK-r1
    request: str
    kind: str  # pickup | putdown | check
    place: str
    colour: str | None = None
    item_kind: str | None = None
    deadline: float | None = None


@dataclass(frozen=True)
class Evaluation:
    violations: tuple[str, ...]
    cost: float  # metres driven
    finish: float  # estimated sim time at the end
    weight: int = 0  # of the violations: a put-down before its pick-up outweighs every missed deadline

    def key(self) -> tuple[int, float]:
        return (self.weight, self.cost)


Exclusive = frozenset[frozenset[str]]  # pairs of request ids never to be carried together


@dataclass(frozen=True)
class Constraints:
    """What schedule debugging adds to the courier's plan: request pairs never on board together
    (SEPARATE-LETTERS), requests delivered before anything else, in order (MOVE-EARLIER), and
    opportunities not taken while an urgent request is undelivered (POSTPONE-OPPORTUNITIES)."""

    exclusive: Exclusive = frozenset()
    urgent: tuple[str, ...] = ()
    postponed: frozenset[str] = frozenset()

    def requests(self) -> set[str]:
        return {r for pair in self.exclusive for r in pair} | set(self.urgent) | set(self.postponed)


class _Legs:
    """Where each step is and what driving between steps costs, looked up once per schedule: the
    repair evaluates hundreds of candidate orders of the same steps."""

    __slots__ = ("km", "closed", "places", "costs")

    def __init__(self, km: MapKnowledge, closed: set[str] | frozenset[str]) -> None:
        self.km, self.closed = km, closed
        self.places: dict[str, tuple[float, float, str]] = {}
        self.costs: dict[tuple[Any, Any], float] = {}

    def there(self, place: str) -> tuple[float, float, str]:
        found = self.places.get(place)
        if found is None:
            p = self.km.place(place)
            found = self.places[place] = (p.x, p.y, p.room)
        return found

    def cost(self, here: tuple[float, float, str], there: tuple[float, float, str]) -> float:
        key = (here, there)
        d = self.costs.get(key)
        if d is None:
            d = self.costs[key] = self.km.travel_cost(here, there)
        return d


def _walk(
    order: list[Step],
    start: tuple[float, float, str],
    now: float,
    legs: _Legs,
    on_board: dict[str, str | None] | None,
    exclusive: Exclusive,
    urgent: tuple[str, ...],
    explain: bool,
) -> tuple[list[str], int, float, float]:
    """Drive `order` in the estimate: (the violations, described if `explain`, their number,
    the cost, the finish time)."""
    board = dict(on_board or {})
    violations: list[str] = []
    n_violations = 0
    picked = set(board)
    here, t, cost = start, now, 0.0
    due = [r for r in urgent if any(s.request == r and s.kind == "putdown" for s in order)] if urgent else []
    n = len(order)
    for i, step in enumerate(order):
        if due and step.request not in due:
            n_violations += 1
            if explain:
                violations.append(f"{step.name} before the delivery of urgent {due[0]}")
        there = legs.there(step.place)
        d = legs.cost(here, there)
        penalty = CLOSED_PENALTY * (n - i) / n if there[2] in legs.closed else 0.0
        cost, t, here = cost + d + penalty, t + d / SPEED + HANDLING, there
        if step.kind == "pickup":
            if step.item_kind == "letter" and step.colour is not None and _on_board(step.colour, board):
                n_violations += 1
                if explain:
                    violations.append(f"two {step.colour} letters on board at {step.name}")
            if exclusive:
                together = [other for other in board if frozenset((step.request, other)) in exclusive]
                n_violations += len(together)
                if explain:
                    violations += [
                        f"{step.request} and {o} on board together at {step.name}" for o in together
                    ]
            board[step.request] = step.colour if step.item_kind == "letter" else None
            picked.add(step.request)
        elif step.kind == "putdown":
            if step.request not in picked:
                n_violations += n + 1  # a hard constraint: worse than every deadline missed
                if explain:
                    violations.append(f"{step.name} before its pick-up")
            board.pop(step.request, None)
            if step.request in due:
                due.remove(step.request)
            if step.deadline is not None and t > step.deadline:
                n_violations += 1
                if explain:
                    violations.append(f"{step.name} misses its deadline by {t - step.deadline:.0f} s")
    return violations, n_violations, cost, t


def _on_board(colour: str, board: dict[str, str | None]) -> bool:
    """Whether a letter of `colour` is on `board` (a loop: it runs for every candidate order)."""
    for c in board.values():
        if c and c == colour:
            return True
    return False


def evaluate(
    order: list[Step],
    start: tuple[float, float, str],
    now: float,
    km: MapKnowledge,
    on_board: dict[str, str | None] | None = None,
    closed: set[str] | frozenset[str] = frozenset(),
    exclusive: Exclusive = frozenset(),
    urgent: tuple[str, ...] = (),
) -> Evaluation:
    """Cost and constraint violations of executing `order` from `start` at `now`.

    `on_board` maps requests already loaded to their letter colour (None: not a letter or
    unknown colour). Steps in rooms behind doors believed `closed` cost more the earlier they
    come (the assumption monitor P-3 pushes them late: the door may open meanwhile).
    """
    violations, weight, cost, t = _walk(
        order, start, now, _Legs(km, closed), on_board, exclusive, urgent, True
    )
    return Evaluation(tuple(violations), cost, t, weight)


def hallway_sort(
    steps: list[Step], start: tuple[float, float, str], km: MapKnowledge, westward: bool
) -> list[Step]:
    """A sweep along the hallway: steps by the x of their doorway, beginning on the robot's side."""

    def x_of(step: Step) -> float:
        p = km.place(step.place)
        return km.door_centre_x(p.room) if p.room in km.doors else p.x

    x0 = start[0]
    ahead = sorted((s for s in steps if (x_of(s) <= x0) == westward), key=x_of, reverse=westward)
    back = sorted((s for s in steps if (x_of(s) <= x0) != westward), key=x_of, reverse=not westward)
    return ahead + back


def repair(
    order: list[Step],
    start: tuple[float, float, str],
    now: float,
    km: MapKnowledge,
    on_board: dict[str, str | None] | None = None,
    closed: set[str] | frozenset[str] = frozenset(),
    rounds: int = 20,
    exclusive: Exclusive = frozenset(),
    urgent: tuple[str, ...] = (),
    *,
    keys: dict[tuple[int, ...], tuple[int, float]] | None = None,
) -> list[Step]:
    """Reinsert steps at their least-cost positions until nothing improves.

    `keys`: the key of each order met so far, by the identity of its steps, to share between
    repairs of the same steps with the same arguments (reinsertions make the same order many
    times: a step put back where it was, two neighbours swapped either way round; and the
    repairs of both hallway sweeps meet the same orders)."""
    legs = _Legs(km, closed)
    if keys is None:
        keys = {}

    def key(cand: list[Step]) -> tuple[int, float]:
        ids = tuple(map(id, cand))
        found = keys.get(ids)
        if found is None:
            _, n_violations, cost, _ = _walk(cand, start, now, legs, on_board, exclusive, urgent, False)
            found = keys[ids] = (n_violations, cost)
        return found

    best = list(order)
    best_key = key(best)
    for _ in range(rounds):
        move = None
        for i, step in enumerate(best):
            rest = best[:i] + best[i + 1 :]
            for j in range(len(rest) + 1):
                cand = rest[:j] + [step] + rest[j:]
                k = key(cand)
                if k < best_key and (move is None or k < move[1]):
                    move = (cand, k)
        if move is None:
            break
        best, best_key = move
    return best


def generate_schedule(
    steps: list[Step],
    start: tuple[float, float, str],
    now: float,
    km: MapKnowledge,
    on_board: dict[str, str | None] | None = None,
    closed: set[str] | frozenset[str] = frozenset(),
    exclusive: Exclusive = frozenset(),
    urgent: tuple[str, ...] = (),
) -> tuple[list[Step], Evaluation]:
    """The schedule: the better of the two hallway sweeps, each repaired."""
    if not steps:
        return [], Evaluation((), 0.0, now)
    order, ev = _schedule(
        tuple(steps),
        start,
        now,
        km,
        tuple(sorted((on_board or {}).items(), key=lambda kv: kv[0])),
        frozenset(closed),
        exclusive,
        urgent,
    )
    return list(order), ev


@lru_cache(maxsize=4096)
def _schedule(
    steps: tuple[Step, ...],
    start: tuple[float, float, str],
    now: float,
    km: MapKnowledge,
    on_board: tuple[tuple[str, str | None], ...],
    closed: frozenset[str],
    exclusive: Exclusive,
    urgent: tuple[str, ...],
) -> tuple[tuple[Step, ...], Evaluation]:
    """`generate_schedule`, kept: the scenarios of a projection ask for the same schedules (the
    first of every scenario, and the ones made before their draws part)."""
    board = dict(on_board)
    candidates = []
    keys: dict[tuple[int, ...], tuple[int, float]] = {}  # of the orders of these very steps
    for westward in (True, False):
        order = repair(
            hallway_sort(list(steps), start, km, westward),
            start,
            now,
            km,
            board,
            closed,
            exclusive=exclusive,
            urgent=urgent,
            keys=keys,
        )
        candidates.append((evaluate(order, start, now, km, board, closed, exclusive, urgent).key(), order))
    _, order = min(candidates, key=lambda c: c[0])
    return tuple(order), evaluate(order, start, now, km, board, closed, exclusive, urgent)
