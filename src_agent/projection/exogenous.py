"""Exogenous events of a projection (book §4.3, §4.4.3): p→e rules, timed events, e→p rules.

* A **p→e rule** ("while cond with an average spacing of τ occurs ev") makes events of one
  kind Poisson-distributed over every stretch of time in which its condition holds: a door
  closes while it is open, opens while it is closed, a person leaves while present, a new
  request arrives.
* A **timed event** is one about whose time something is known (Dieter back from lunch around
  12:25): a start event makes `before-…` persist for a sampled wait; the event occurs when it
  ceases.
* An **e→p rule** ("if cond then with probability θ event ev causes effs") gives an event
  probabilistic effects (a load that fails, a door seen ajar).

`ExogenousEvents.next_between(t_last, t_next)` is the book's generic algorithm (L1947): the
conditions hold unchanged from the last event to the next endogenous one, so for every enabled
rule draw whether it occurs in between and when; the earliest is asserted and projection goes
on from it. Drawing the earliest of independent Poisson processes is drawing one process with
the summed rate and picking a rule in proportion to its rate — the same distribution with one
random number for all rules, which keeps a projection step cheap; and the first occurrence in
the interval is drawn from the exponential, not uniformly (exact for any interval length).

The draw is made between every two events of a projection, so which rules are enabled is
looked up cheaply: a rule whose condition is a state variable having a value (`StateIs`: a
door of the projected world is open) is judged together with all the others of its states
mapping, from the values they test (one itemgetter), and the enabled rules and their summed
rate are kept per those values and the values of the other conditions: the same rules, the
same sum, the same random numbers as evaluating every condition.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Hashable, Mapping
from dataclasses import dataclass, field
from operator import itemgetter
from typing import Any


class StateIs:
    """The condition of a p→e rule that a state variable has a value: ``states[key] == value``
    (e.g. ``StateIs(world.doors, "A-120", "open")``). A plain callable like any condition;
    `ExogenousEvents` judges the rules of one `states` mapping together."""

    __slots__ = ("states", "key", "value")

    def __init__(self, states: Mapping[Any, Any], key: Hashable, value: Any) -> None:
        self.states, self.key, self.value = states, key, value

    def __call__(self) -> bool:
        return bool(self.states[self.key] == self.value)


@dataclass
class PoissonRule:
    """p→e rule `name`: while `enabled()` with an average spacing of `spacing` s occurs `fire()`."""

    name: str
    spacing: float  # τ, sim s
    enabled: Callable[[], bool]
    fire: Callable[[float], None]
    rate: float = field(init=False, repr=False, compare=False)  # 1/τ, per sim s

    def __post_init__(self) -> None:
        if not self.spacing > 0:
            raise ValueError(f"p→e rule {self.name}: the average spacing must be > 0, not {self.spacing}")
        self.rate = 1.0 / self.spacing


@dataclass
class EffectRule:
    """e→p rule: when the event occurs and `cond()` holds, with probability θ it has its effects."""

    name: str
    probability: float
    cond: Callable[[], bool] = lambda: True

    def __post_init__(self) -> None:
        if not 0.0 <= self.probability <= 1.0:
            raise ValueError(f"e→p rule {self.name}: probability {self.probability} is not in [0, 1]")

    def applies(self, rng: random.Random) -> bool:
        return self.cond() and (self.probability >= 1.0 or rng.random() < self.probability)


class ExogenousEvents:
    """The p→e rules of one projected world and the draws of their next occurrence."""

    def __init__(self, rng: random.Random) -> None:
        self.rng = rng
        self.rules: list[PoissonRule] = []
        self.drawn = 0  # occurrences asserted
        self._polled: list[Callable[[], bool]] = []  # the conditions that are not StateIs
        # per mapping of StateIs conditions: the mapping and what reads the values they test
        self._states: list[tuple[Mapping[Any, Any], Callable[[Mapping[Any, Any]], Any]]] | None = []
        # (values of the polled conditions, values the StateIs conditions test) -> enabled rules
        # and their summed rate (add rules with `add`)
        self._enabled: dict[tuple[Any, ...], tuple[list[PoissonRule], float]] = {}

    def add(self, rule: PoissonRule) -> None:
        self.rules.append(rule)
        self._enabled.clear()
        self._states = None  # made again when next asked (a world adds its rules in a row)
        if not isinstance(rule.enabled, StateIs):
            self._polled.append(rule.enabled)

    def _state_readers(self) -> list[tuple[Mapping[Any, Any], Callable[[Mapping[Any, Any]], Any]]]:
        """Per mapping of StateIs conditions: the mapping and an itemgetter of the keys they test."""
        tests: dict[int, tuple[Mapping[Any, Any], list[Hashable]]] = {}
        for r in self.rules:
            if isinstance(r.enabled, StateIs):
                tests.setdefault(id(r.enabled.states), (r.enabled.states, []))[1].append(r.enabled.key)
        return [(m, itemgetter(*dict.fromkeys(keys))) for m, keys in tests.values()]

    def next_between(self, t_last: float, t_next: float) -> tuple[float, PoissonRule] | None:
        """The earliest exogenous event in (t_last, t_next), if any is drawn to occur there."""
        if t_next <= t_last:
            return None
        enabled, total = self._enabled_now()
        if not enabled:
            return None
        wait = self.rng.expovariate(total)
        if t_last + wait >= t_next:
            return None
        pick = self.rng.random() * total
        for rule in enabled:
            pick -= rule.rate
            if pick < 0:
                return t_last + wait, rule
        return t_last + wait, enabled[-1]

    def _enabled_now(self) -> tuple[list[PoissonRule], float]:
        """The rules enabled now, in order, and the sum of their rates (see the module docstring)."""
        states = self._states
        if states is None:
            states = self._states = self._state_readers()
        key = (tuple([cond() for cond in self._polled]), tuple([read(m) for m, read in states]))
        try:
            found = self._enabled.get(key)
        except TypeError:  # a value that is not hashable: judge every condition
            return self._judge()
        if found is None:
            found = self._enabled[key] = self._judge()
        return found

    def _judge(self) -> tuple[list[PoissonRule], float]:
        enabled = [r for r in self.rules if r.enabled()]
        return enabled, math.fsum([r.rate for r in enabled])
