"""The capture server's side of one processing server: where requests wait and are sent from.

Requests (jobs) wait while their server is (re)starting or being reconfigured and go out when it
is ready. A job the server had in hand when it died is sent once more, to the restarted server,
after its operator modules are loaded again; if the server dies a second time over it (a poison
request: an operator that crashes on this input), the job fails with the reason instead of
crashing the server for ever. Every job has a deadline: past it, it fails with what it waited
for. A request that comes back unanswered (nobody served it: routes not there yet, or the server
went away) is held for a moment — the watchdog reports a death within milliseconds, which then
counts as an attempt — and sent again if the server is still the same and ready.

Plain class: sending (over the bus), scheduling and the clock are passed in.
"""

from __future__ import annotations

import itertools
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

MAX_ATTEMPTS = 2  # deliveries to a server that then died
UNANSWERED_HOLD = 0.3  # s to wait for the watchdog's verdict on an unanswered request


@dataclass
class Job:
    request: dict[str, Any]  # the control message
    what: str  # for messages: "canny on image 7"
    deadline: float  # monotonic s
    on_done: Callable[[dict[str, Any], Job], None]
    on_fail: Callable[[str], None]
    attempts: int = 0
    retried: bool = False
    finished: bool = False
    sent_to: int = 0  # pid of the server incarnation that has it
    token: int = field(default=0, repr=False)


class Dispatcher:
    def __init__(
        self,
        server: str,
        send: Callable[[dict[str, Any], float, Callable[[Any], None]], None],
        later: Callable[[float, Callable[[], None]], Any],
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.server = server
        self._send_fn, self._later, self._clock = send, later, clock
        self.ready = False
        self.pid = 0
        self.state = "starting"
        self.waiting: deque[Job] = deque()
        self.inflight: dict[int, Job] = {}
        self._tokens = itertools.count(1)
        self.retries = 0

    def submit(self, job: Job) -> None:
        self.waiting.append(job)
        self._flush()

    # ------------------------------------------------------------------ server state
    def set_ready(self, pid: int) -> None:
        self.ready, self.pid, self.state = True, pid, "ready"
        self._flush()

    def set_state(self, state: str) -> None:
        """Not ready: starting | configuring (requests wait)."""
        self.ready, self.state = False, state

    def server_down(self, pid: int, reason: str) -> None:
        """The server (incarnation `pid`) died: its jobs are retried once, or fail."""
        self.ready, self.state = False, "restarting"
        lost = [j for j in self.inflight.values() if j.sent_to == pid]
        for job in lost:
            self.inflight.pop(job.token, None)
        for job in reversed(lost):  # keep their order at the head of the queue
            job.attempts += 1
            if job.attempts >= MAX_ATTEMPTS:
                self._fail(
                    job,
                    f"{self.server} {reason} while running {job.what}, "
                    "and again after its restart; not retried again",
                )
            else:
                job.retried = True
                self.retries += 1
                self.waiting.appendleft(job)

    def expire(self) -> None:
        """Fail waiting jobs past their deadline (the owner calls this periodically)."""
        now = self._clock()
        for job in [j for j in self.waiting if now >= j.deadline]:
            self.waiting.remove(job)
            self._fail(job, f"timed out waiting for {self.server} ({self.state})")

    def fail_all(self, reason: str) -> None:
        for job in list(self.waiting) + list(self.inflight.values()):
            self._fail(job, reason)
        self.waiting.clear()
        self.inflight.clear()

    # ------------------------------------------------------------------ sending
    def _flush(self) -> None:
        while self.ready and self.waiting:
            self._send(self.waiting.popleft())

    def _send(self, job: Job) -> None:
        remaining = job.deadline - self._clock()
        if remaining <= 0:
            self._fail(job, f"timed out waiting for {self.server}")
            return
        job.token = next(self._tokens)
        job.sent_to = self.pid
        self.inflight[job.token] = job
        token = job.token
        self._send_fn(job.request, remaining, lambda reply: self._on_reply(token, reply))

    def _on_reply(self, token: int, reply: Any) -> None:
        job = self.inflight.get(token)
        if job is None:
            return  # a reply for a job already retried or failed
        if reply is None:
            if self._clock() < job.deadline - 0.05:
                self._later(UNANSWERED_HOLD, lambda: self._resend(token))
            else:
                self.inflight.pop(token, None)
                self._fail(job, f"no reply from {self.server} before the deadline")
            return
        self.inflight.pop(token, None)
        if reply.ok:
            job.finished = True
            job.on_done(reply.data if isinstance(reply.data, dict) else {}, job)
        else:
            self._fail(job, f"{self.server}: {reply.error}")

    def _resend(self, token: int) -> None:
        job = self.inflight.pop(token, None)
        if job is None:
            return  # the watchdog has counted it against a dead server meanwhile
        if self.ready and job.sent_to == self.pid:
            self._send(job)
        else:
            self.waiting.appendleft(job)

    def _fail(self, job: Job, reason: str) -> None:
        if not job.finished:
            job.finished = True
            job.on_fail(reason)
