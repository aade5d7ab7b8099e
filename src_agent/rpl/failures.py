"""Plan failures: the values that end a failed task and travel up the task tree.

RPL signals failures with a description such as ``":nobody-loaded-a-letter"`` plus data,
and control structures catch them (``with_failure_handler``) or combine them
(``try_par`` fails only when every alternative failed). A :class:`Failure` is plain data so it
can be printed, matched by keyword and stored in traces; :class:`PlanFailure` is the Python
exception that carries it through the interpreter's generator stack.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass
class Failure:
    """Why a task failed.

    ``description`` is the book's failure string (``":uncompleted-turn :angle 12"``); its first
    token is the ``keyword`` that failure handlers match on. ``path`` is the code path of the
    task that signalled it; ``causes`` holds the failures of alternatives that all failed.
    """

    description: str
    data: dict[str, Any] = field(default_factory=dict)
    path: tuple[int, ...] | None = None
    causes: tuple[Failure, ...] = ()

    @property
    def keyword(self) -> str:
        """First token of the description: the name handlers catch (``:nobody-loaded-a-letter``)."""
        parts = self.description.split()
        return parts[0] if parts else ""

    def __str__(self) -> str:
        extra = " ".join(f":{k} {v!r}" for k, v in self.data.items())
        return f"{self.description} {extra}".strip()


class PlanFailure(Exception):
    """Raised inside the interpreter when a task fails; carries the :class:`Failure`."""

    def __init__(self, failure: Failure):
        super().__init__(str(failure))
        self.failure = failure


class Stalled(RuntimeError):
    """The virtual clock ran out of events while the awaited task was still running."""
