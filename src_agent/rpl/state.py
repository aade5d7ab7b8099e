"""Execution state of restartable plans, kept outside the interpreter's stack (book 3.3.2).

A restartable delivery step records whether its object is ``to-be-acquired``, ``loaded`` or
``delivered`` under a stable step id. Because the record lives here and not in a task, a plan
that is evaporated and started anew (a deactivation, or a revision swapped in) reads it and skips
what is done. A store can be shared by several interpreters (e.g. the executor and a projector
that starts from the executor's state) and copied for what-if projection.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any


class StateStore:
    """Step id → execution state, with a log of every change (time, key, value)."""

    def __init__(self, initial: dict[Any, Any] | None = None):
        self._states: dict[Any, Any] = dict(initial or {})
        self.log: list[tuple[float, Any, Any]] = []

    def get(self, key: Any, default: Any = None) -> Any:
        return self._states.get(key, default)

    def set(self, key: Any, value: Any, at: float = 0.0) -> None:
        self._states[key] = value
        self.log.append((at, key, value))

    def __contains__(self, key: object) -> bool:
        return key in self._states

    def __iter__(self) -> Iterator[Any]:
        return iter(self._states)

    def snapshot(self) -> dict[Any, Any]:
        return dict(self._states)

    def copy(self) -> StateStore:
        return StateStore(self._states)
