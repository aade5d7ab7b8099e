"""The control scheduler of a processing server (book Fig. 2.9).

Parsed control messages wait in one queue and run one at a time, in arrival order, each in its
own turn of the module's event loop — so the heartbeat timer runs between two requests, and only
a single request that blocks for long (a hang) silences it. The queue is bounded: beyond
`limit` waiting requests a new one is refused as busy rather than queued for ever.
"""

from __future__ import annotations

import logging
import time
from collections import deque
from collections.abc import Callable
from typing import Any

log = logging.getLogger(__name__)


class ControlScheduler:
    def __init__(
        self, post: Callable[[Callable[[], Any]], None], execute: Callable[[Any], Any], limit: int = 64
    ) -> None:
        self._post = post
        self._execute = execute
        self.limit = limit
        self._queue: deque[tuple[Any, Callable[[Any], None], Callable[[str], None]]] = deque()
        self._scheduled = False
        self.done = 0
        self.failed = 0
        self.busy_s = 0.0

    def __len__(self) -> int:
        return len(self._queue)

    def submit(self, request: Any, on_done: Callable[[Any], None], on_fail: Callable[[str], None]) -> None:
        if len(self._queue) >= self.limit:
            on_fail(f"busy: {len(self._queue)} requests waiting")
            return
        self._queue.append((request, on_done, on_fail))
        if not self._scheduled:
            self._scheduled = True
            self._post(self._run_next)

    def _run_next(self) -> None:
        self._scheduled = False
        if not self._queue:
            return
        request, on_done, on_fail = self._queue.popleft()
        t0 = time.perf_counter()
        try:
            result = self._execute(request)
        except ValueError as exc:
            self.failed += 1
            on_fail(str(exc))
        except Exception as exc:  # an operator's bug fails its request, not the server
            self.failed += 1
            log.exception("request %r failed", request)
            on_fail(f"internal error: {type(exc).__name__}: {exc}")
        else:
            self.done += 1
            on_done(result)
        finally:
            self.busy_s += time.perf_counter() - t0
            if self._queue and not self._scheduled:
                self._scheduled = True
                self._post(self._run_next)
