"""`Bus`: one zenoh session per process, with typed pub/sub, request/reply and latched state.

Every callback that zenoh runs on its own threads only hands the raw sample to the owning
`EventLoop`; decoding, validation and the module's handler run there. A payload that fails to
decode, or that its handler refuses with `ValueError`, is counted per key, logged once per key
and kind of error, and dropped. A payload larger than its subscription's or service's limit is
dropped before it is copied out of zenoh (a flood of 10 MB samples once took a module from 1.5
to 3.8 GiB).

Expensive services run their handler on a worker thread of their own (`serve(worker=...)`)
behind a bounded queue, so requests never starve the loop's heartbeat: a module whose loop is
busy for 3 s is killed by the HLI as hung, and four parallel 20-via plans once did just that.

Route readiness: zenoh learns of another process's subscribers and queryables a moment after
that process (or this session) appears, and a publication or query made before is lost or
unanswered. `wait_routable` / `when_routable` wait for zenoh's own word (the matching status
of a publisher or of a querier) instead of a guessed delay; `call`, `call_async` and
`get_latched` wait so, up to `ROUTE_WAIT`, for a service whose route is not known yet. A
subscription reaches a peer before any query this session sends it afterwards, so a reply to
a call proves the peer will also route its publications to subscriptions declared before it.
"""

from __future__ import annotations

import logging
import os
import re
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any, TypeVar, overload

import zenoh

from tcx import keys
from tcx.codec import DecodeError, decode, encode
from tcx.loop import EventLoop
from tcx.messages import Call, Reply
from tcx.schema import Message
from tcx.secure_run import session_config
from tcx.topics import Topic

log = logging.getLogger(__name__)
M = TypeVar("M", bound=Message)
T = TypeVar("T")


# s a call waits at most for zenoh to know a route to its service (a session that just opened, a
# module that just started): beyond it, a service without a route is unavailable, not slow.
ROUTE_WAIT = 1.0
MAX_ROUTES = 256  # routes followed per bus; the oldest nobody waits for is dropped beyond
MIB = 1024 * 1024
# Default size limit of a subscribed sample and of a service request. The largest legitimate
# ones are mails (the SMTP stub takes up to 2 MiB; the email server publishes what it read, cut
# at 4 MiB) and `send` requests (bodies up to 1 MiB); camera images travel in replies, which
# are not limited. Callers that receive more pass `max_payload` / `max_request`.
MAX_PAYLOAD = 4 * MIB
WORKER_QUEUE = 4  # requests waiting for a worker (besides the one it runs) before "busy"
LOOP_WAIT = 5.0  # s a worker waits for the loop in `on_loop` before giving up
MAX_LOGGED = 1000  # distinct (key, kind) warnings per bus: hostile input cannot grow the set for ever
_VARIABLE = re.compile(r"'[^']*'|\"[^\"]*\"|[-+]?\d[\w.+-]*")


def _kind(exc: Exception) -> str:
    """The kind of an error, for logging it once: its text before the first colon, with quoted
    values and numbers masked (otherwise every distinct bad colour would be a new kind)."""
    return _VARIABLE.sub("_", str(exc).split(":")[0])[:80]


class Deferred:
    """Returned by a service handler that answers later (e.g. after asking another module)."""

    def __init__(self) -> None:
        self._send: Callable[[Reply], None] | None = None
        self._early: Reply | None = None
        # A worker's handler binds while the loop may already resolve: the hand-over is locked.
        self._lock = threading.Lock()

    def resolve(self, data: Any = None) -> None:
        self._deliver(data if isinstance(data, Reply) else Reply(ok=True, data=data))

    def reject(self, error: str) -> None:
        self._deliver(Reply(ok=False, error=error))

    def _deliver(self, reply: Reply) -> None:
        with self._lock:
            send, self._send = self._send, None
            if send is None:
                self._early = reply
        if send is not None:
            send(reply)

    def _bind(self, send: Callable[[Reply], None]) -> None:
        with self._lock:
            early = self._early
            if early is None:
                self._send = send
        if early is not None:
            send(early)


class Unavailable(RuntimeError):
    """A request that no server answered (no server, or it did not reply in time)."""


def is_service_key(key: str) -> bool:
    """Whether `key` names a queryable by the conventions of `tcx.keys` (`srv/<name>`, an
    action's goal, cancel or get_result); other keys are data keys (subscribers)."""
    parts = key.split("/")
    return "srv" in parts[:-1] or (len(parts) > 2 and parts[-3] == "act" and parts[-1] in keys.ACT_QUERIES)


class _Route:
    """What zenoh knows of the way to a key: the matching status of a publisher (subscribers
    exist) or of a querier (queryables exist), kept up to date by a matching listener."""

    __slots__ = ("entity", "own", "listener", "matching", "changes", "waiters")

    def __init__(self, entity: Any, own: bool) -> None:
        self.entity = entity  # a querier this route declared (own), or the bus's publisher
        self.own = own
        self.listener: Any = None
        self.matching = False
        self.changes = 0  # matching events seen: an initial reading older than one is stale
        self.waiters: list[_Waiter] = []


class _Waiter:
    """One `when_routable` request: `fn(ok)` runs on the loop once, True or on timeout False."""

    __slots__ = ("fn", "timer", "done")

    def __init__(self, fn: Callable[[bool], Any]) -> None:
        self.fn = fn
        self.timer: Any = None
        self.done = False


class _Subscription:
    """One `subscribe`: what runs on zenoh's thread (`on_sample`: size check, copy, hand-off)
    and on the loop (`deliver`: decode, validate, handler). Bound methods made once and
    arguments passed along with the post: no closure is allocated per sample."""

    __slots__ = (
        *("bus", "key", "cls", "handler", "max_payload", "fixed", "trace"),
        *("_post", "_post_latest", "_deliver", "on_sample"),
    )

    def __init__(
        self,
        bus: Bus,
        key: str,
        cls: type[Message],
        handler: Callable[[Any, str], Any],
        latest: bool,
        max_payload: int,
    ) -> None:
        self.bus, self.key, self.cls, self.handler, self.max_payload = bus, key, cls, handler, max_payload
        self.fixed = "*" not in key and "$" not in key  # a concrete key: one slot for its newest sample
        self.trace = bus.trace  # instrumented (bench/bus.py) if the bus traced when it subscribed
        self._post, self._post_latest = bus.loop.post, bus.loop.post_latest
        traced = self.trace is not None
        self._deliver = self.deliver_traced if traced else self.deliver
        if traced:
            self.on_sample = self._on_sample_traced
        elif latest:
            self.on_sample = self._on_sample_latest
        else:
            self.on_sample = self._on_sample_fifo

    def _too_big(self, sample: zenoh.Sample, size: int) -> None:
        self.bus._count_soon(
            str(sample.key_expr),
            ValueError(f"payload of {size} bytes exceeds the limit of {self.max_payload}"),
        )

    def _on_sample_fifo(self, sample: zenoh.Sample) -> None:
        payload = sample.payload
        size = len(payload)
        if size > self.max_payload:
            self._too_big(sample, size)
            return
        key = str(sample.key_expr)
        if "*" in key:
            self.bus.refuse_wildcard(key)
            return
        self._post(self._deliver, payload.to_bytes(), key)

    def _on_sample_latest(self, sample: zenoh.Sample) -> None:
        payload = sample.payload
        size = len(payload)
        if size > self.max_payload:
            self._too_big(sample, size)
            return
        key = str(sample.key_expr)
        if "*" in key:
            self.bus.refuse_wildcard(key)
        elif self.fixed:
            self._post_latest(self, self._deliver, payload.to_bytes(), key)
        else:
            self._post_latest((self, key), self._deliver, payload.to_bytes(), key)

    def _on_sample_traced(self, sample: zenoh.Sample) -> None:
        t_arrived = time.monotonic()
        payload = sample.payload
        size = len(payload)
        if size > self.max_payload:
            self._too_big(sample, size)
            return
        key = str(sample.key_expr)
        if "*" in key:
            self.bus.refuse_wildcard(key)
            return
        self._post(self._deliver, payload.to_bytes(), key, t_arrived)

    def deliver(self, data: bytes, key: str) -> None:
        try:
            msg: Message = decode(data, self.cls)
        except DecodeError as exc:
            self.bus.count_malformed(key, exc)
            return
        try:
            self.handler(msg, key)
        except ValueError as exc:
            # The message passed its schema but its values are bad input (an unknown colour):
            # the sender's fault, not a bug here, so no traceback per message. Other errors
            # propagate to the loop, which counts them in `errors` and logs the traceback.
            self.bus.count_malformed(key, exc, "message refused by its handler")

    def deliver_traced(self, data: bytes, key: str, t_arrived: float) -> None:
        t_dequeued = time.monotonic()
        try:
            msg: Message = decode(data, self.cls)
        except DecodeError as exc:
            self.bus.count_malformed(key, exc)
            return
        t_decoded = time.monotonic()
        try:
            self.handler(msg, key)
        except ValueError as exc:
            self.bus.count_malformed(key, exc, "message refused by its handler")
        if self.trace is not None:
            self.trace(key, t_arrived, t_dequeued, t_decoded, time.monotonic())


class _Worker:
    """A thread that runs the handlers of the services that name it, one request at a time.

    Its queue is bounded: `submit` refuses a request when `limit` are already waiting, so the
    caller is told "busy" at once instead of waiting behind work it would time out on anyway.
    The services of one worker share its thread, so state that only their handlers touch needs
    no lock; state the loop also changes must be snapshotted or locked by the module.
    """

    def __init__(self, bus_name: str, name: str, limit: int) -> None:
        self.name = name
        self.limit = limit
        self._jobs: deque[tuple[Callable[[], Any], Callable[[str], Any]]] = deque()  # (run, refuse)
        self._cv = threading.Condition()
        self._stopping = False
        self.thread = threading.Thread(target=self._run, name=f"{bus_name}-{name}", daemon=True)
        self.thread.start()

    def __len__(self) -> int:
        return len(self._jobs)

    def submit(self, run: Callable[[], Any], refuse: Callable[[str], Any]) -> bool:
        """Queue `run`; False (nothing queued) when full or stopping. `refuse(reason)` is called
        instead of `run` for a job still waiting when the worker stops."""
        with self._cv:
            if self._stopping or len(self._jobs) >= self.limit:
                return False
            self._jobs.append((run, refuse))
            self._cv.notify()
        return True

    def stop(self) -> None:
        """Stop after the running job; the waiting ones are refused."""
        with self._cv:
            self._stopping = True
            left = list(self._jobs)
            self._jobs.clear()
            self._cv.notify()
        for _run, refuse in left:
            try:
                refuse(f"unavailable: {self.name} is shutting down")
            except Exception:  # the session may be closing under us: the caller times out instead
                log.debug("worker %s: refusing a waiting job failed", self.name)

    def _run(self) -> None:
        while True:
            with self._cv:
                while not self._jobs and not self._stopping:
                    self._cv.wait()
                if self._stopping:
                    return
                run, _refuse = self._jobs.popleft()
            try:
                run()
            except Exception:  # a job reports its own errors; this keeps the worker alive regardless
                if self._stopping:  # replying on a session that is closing
                    log.debug("worker %s: job failed while stopping", self.name, exc_info=True)
                else:
                    log.exception("worker %s: job failed", self.name)


class Bus:
    """A process's connection to the Rhino bus."""

    def __init__(self, name: str, loop: EventLoop | None = None, mode: str = "peer") -> None:
        self.name = name
        self.loop = loop or EventLoop(name)
        self.session = zenoh.open(session_config(mode, name))
        self.malformed: Counter[str] = Counter()
        self._logged: set[tuple[str, str]] = set()
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []
        self._latched: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._routes: dict[tuple[str, bool], _Route] = {}
        self._route_cv = threading.Condition()  # guards the routes' state; never held in a zenoh call
        self._route_decl = threading.Lock()  # serializes declaring routes (never taken by a callback)
        # Instrumentation (bench/bus.py): while set, the subscriptions made keep it and call
        # `trace(key, arrived, dequeued, decoded, handled)` (time.monotonic() stamps) after their
        # handler: arrival on zenoh's thread, start on the loop, decoded, handler done. (A
        # traced subscription is a FIFO: `latest` would drop samples the trace should see.)
        self.trace: Callable[[str, float, float, float, float], Any] | None = None
        self._workers: dict[str, _Worker] = {}
        self.busy: Counter[str] = Counter()  # requests refused per service key because its worker was full

    # ------------------------------------------------------------------ publish
    def publish(self, key: str, msg: Message) -> None:
        self.publish_raw(key, encode(msg))

    def publish_raw(self, key: str, payload: bytes) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            pub = self._publisher(key)
        pub.put(payload)

    def _publisher(self, key: str) -> zenoh.Publisher:
        with self._lock:
            pub = self._publishers.get(key)
            if pub is None:
                pub = self._publishers[key] = self.session.declare_publisher(key)
        return pub

    def latch(self, key: str, msg: Message) -> None:
        """Publish `msg` and keep answering queries on `key` with it (late joiners ask)."""
        self.latch_raw(key, encode(msg))

    def latch_raw(self, key: str, payload: bytes) -> None:
        """`latch` for a message already encoded (a replayed recording's bytes)."""
        first = key not in self._latched
        self._latched[key] = payload
        if first:

            def answer(query: zenoh.Query, k: str = key) -> None:
                self._answer_latched(query, k)

            self._declared.append(self.session.declare_queryable(key, answer))
        self.publish_raw(key, payload)

    def watch_matching(self, key: str, on_change: Callable[[bool], Any]) -> bool:
        """`on_change(matching)` on the loop when subscribers to `key` appear or all vanish.

        Returns whether some subscriber matches already. A publication made before a new
        peer's routes are known is lost; events that must reach someone (unacknowledged
        mail) wait for a match instead of guessing with a delay.
        """
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key) or self.session.declare_publisher(key)
                self._publishers[key] = pub

        def changed(status: zenoh.MatchingStatus) -> None:
            self.loop.post(lambda: on_change(status.matching))

        listener = pub.declare_matching_listener(changed)
        self._declared.append(listener)
        status = pub.matching_status  # a MatchingStatus (zenoh's stubs say bool)
        return bool(getattr(status, "matching", status))

    # ------------------------------------------------------------------ routes
    def routable(self, key: str, *, queryable: bool | None = None) -> bool:
        """Whether zenoh knows a subscriber (data key) or a queryable (service key) for `key` now.

        `queryable` says which; by default a key is a service key by the conventions of
        `tcx.keys` (`is_service_key`). Never blocks; the first question about a key declares
        what follows its route (a publisher's or a querier's matching listener)."""
        return self._route(key, is_service_key(key) if queryable is None else queryable).matching

    def wait_routable(self, key: str, timeout: float, *, queryable: bool | None = None) -> bool:
        """Block until zenoh knows a subscriber (data key) or queryable (service key) for `key`;
        False after `timeout` s without one (or when the bus closes).

        What a publication or a request that must not be lost waits for, instead of a guessed
        sleep: a module that just started, or a session that just opened, has no routes for a
        moment. Not on the loop (it would stall the module): use `when_routable` there."""
        route = self._route(key, is_service_key(key) if queryable is None else queryable)
        if route.matching:
            return True
        deadline = time.monotonic() + timeout
        with self._route_cv:
            while not route.matching and not self._closed:
                left = deadline - time.monotonic()
                if left <= 0:
                    return False
                self._route_cv.wait(left)
            return route.matching and not self._closed

    def when_routable(
        self, key: str, fn: Callable[[bool], Any], timeout: float, *, queryable: bool | None = None
    ) -> None:
        """Non-blocking `wait_routable`: `fn(True)` on the loop as soon as `key` is routable (at
        once if it is), `fn(False)` on the loop after `timeout` s without a route."""
        route = self._route(key, is_service_key(key) if queryable is None else queryable)
        waiter = _Waiter(fn)
        with self._route_cv:
            if not route.matching:
                route.waiters.append(waiter)
        if route.matching:  # already, or it came while the waiter was being queued
            self._fire(route, waiter, True)
            return
        waiter.timer = self.loop.call_later(timeout, lambda: self._fire(route, waiter, False))

    def _fire(self, route: _Route, waiter: _Waiter, ok: bool) -> None:
        with self._route_cv:
            if waiter.done:
                return
            waiter.done = True
            if waiter in route.waiters:
                route.waiters.remove(waiter)
        if waiter.timer is not None:
            waiter.timer.cancel()
        self.loop.post(waiter.fn, ok)

    def _route(self, key: str, queryable: bool) -> _Route:
        route = self._routes.get((key, queryable))
        if route is not None:
            return route
        dropped: _Route | None = None
        with self._route_decl:  # zenoh is called under this lock, never under `_route_cv`
            route = self._routes.get((key, queryable))
            if route is not None:
                return route
            if queryable:
                route = _Route(self.session.declare_querier(key), own=True)
            else:
                route = _Route(self._publishers.get(key) or self._publisher(key), own=False)

            def on_status(status: zenoh.MatchingStatus, route: _Route = route) -> None:
                self._set_matching(route, status.matching)  # on zenoh's thread: a flag and a post

            route.listener = route.entity.declare_matching_listener(on_status)
            seen = route.changes
            matching = bool(route.entity.matching_status.matching)
            with self._route_cv:
                if route.changes == seen:  # no event came meanwhile: the reading is current
                    route.matching = matching
                self._routes[(key, queryable)] = route
                if len(self._routes) > MAX_ROUTES:
                    oldest = next((rk for rk, r in self._routes.items() if not r.waiters), None)
                    if oldest is not None and oldest != (key, queryable):
                        dropped = self._routes.pop(oldest)
        if dropped is not None:
            self._undeclare_route(dropped)
        return route

    def _set_matching(self, route: _Route, matching: bool) -> None:
        with self._route_cv:
            route.changes += 1
            route.matching = matching
            self._route_cv.notify_all()
            waiters = route.waiters if matching else []
            if matching:
                route.waiters = []
        for waiter in waiters:
            self._fire(route, waiter, True)

    @staticmethod
    def _undeclare_route(route: _Route) -> None:
        for entity in (route.listener, route.entity if route.own else None):
            if entity is not None:
                try:
                    entity.undeclare()
                except Exception:  # the session may already be gone
                    pass

    def _answer_latched(self, query: zenoh.Query, key: str) -> None:
        # Replying needs no module state, so it is safe on zenoh's thread and never blocks.
        with query:
            query.reply(key, self._latched[key])

    # ------------------------------------------------------------------ subscribe
    def subscribe(
        self,
        key: str,
        cls: type[M],
        handler: Callable[[M, str], Any],
        latest: bool = False,
        max_payload: int = MAX_PAYLOAD,
    ) -> None:
        """Call `handler(msg, key)` on the loop for each valid sample on `key`.

        `latest=True` is a ring channel per concrete key: the newest sample wins (sensors);
        otherwise a FIFO (commands, events). A sample of more than `max_payload` bytes is
        dropped on zenoh's thread before it is copied, and counted as malformed: a FIFO of
        copies of a flood of big samples is what exhausted memory.
        """

        sub = _Subscription(self, key, cls, handler, latest, max_payload)
        self._declared.append(self.session.declare_subscriber(key, sub.on_sample))

    def tap_raw(
        self, key: str, handler: Callable[[bytes, str, float], Any], max_payload: int = MAX_PAYLOAD
    ) -> None:
        """`handler(payload, key, wall_time)` on zenoh's own thread for every sample on `key`,
        undecoded (the recorder keeps the exact bytes). Like `on_direct`, only for a handler that
        takes a microsecond and never blocks — it queues the bytes for work done elsewhere."""
        wall = time.time

        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload
            size = len(payload)
            if size > max_payload:
                too_big = ValueError(f"payload of {size} bytes exceeds the limit of {max_payload}")
                self._count_soon(str(sample.key_expr), too_big)
                return
            try:
                handler(payload.to_bytes(), str(sample.key_expr), wall())
            except Exception as exc:  # a bug here must not reach zenoh's thread
                self._count_soon(str(sample.key_expr), exc)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def on_direct(self, topic: Topic[M], handler: Callable[[M], Any]) -> None:
        """`handler(msg)` on zenoh's own thread, without waking the loop: only for a handler
        that takes a few microseconds, never blocks and touches nothing the loop reads but by
        one atomic swap (the clock's reading). The loop then sleeps
        through samples that need no work of it: 50 clock ticks a wall second once woke every
        module 50 times a second."""
        cls = topic.schema

        def on_sample(sample: zenoh.Sample) -> None:
            payload = sample.payload
            if len(payload) > MAX_PAYLOAD:
                return
            if "*" in (key := str(sample.key_expr)):
                self.refuse_wildcard(key)
                return
            try:
                msg = decode(payload.to_bytes(), cls)
            except DecodeError as exc:
                self._count_soon(topic.key, exc)
                return
            try:
                handler(msg)
            except Exception as exc:  # a bug here must not reach zenoh's thread
                self._count_soon(topic.key, exc)

        self._declared.append(self.session.declare_subscriber(topic.key, on_sample))

    def refuse_wildcard(self, key: str) -> None:
        """Drop a sample put on a key expression with wildcards (`rhino/**`), counted as malformed:
        no module publishes one, and zenoh would deliver it to every subscriber it covers, past
        the router's access rules, which match a put by the keys a rule's expression includes
        (docs/security.md)."""
        self._count_soon(key, ValueError(f"a put on the wildcard key expression {key!r}"))

    def count_malformed(self, key: str, exc: Exception, what: str = "dropped malformed message") -> None:
        """Count a bad message on `key`; log it once per key and kind of error (on the loop)."""
        self.malformed[key] += 1
        sig = (key, f"{what}/{_kind(exc)}")
        if sig not in self._logged and len(self._logged) < MAX_LOGGED:
            self._logged.add(sig)
            log.warning("%s: %s on %s: %s", self.name, what, key, exc)

    def _count_soon(self, key: str, exc: Exception) -> None:
        """`count_malformed` from a zenoh or worker thread: the counters belong to the loop."""
        self.loop.post(self.count_malformed, key, exc)

    # ------------------------------------------------------------------ services
    def serve(
        self,
        key: str,
        handler: Callable[[Any], Any],
        req_cls: type[Message] = Call,
        *,
        worker: str | None = None,
        queue: int = WORKER_QUEUE,
        max_request: int = MAX_PAYLOAD,
    ) -> None:
        """Answer queries on `key`; `handler(args)` returns the reply data (or a `Deferred`).

        A handler that raises `ValueError` (bad request) or any other error gets an
        `ok=False` reply with the message, so the caller learns why instead of timing out.

        The handler runs on the loop, unless `worker` names a worker thread: then it runs
        there, so a request that computes for seconds never delays the heartbeat (the HLI
        kills a module whose heartbeat is 3 s late). Services naming the same worker share
        its thread (their handlers never run concurrently) and its queue of at most `queue`
        waiting requests (the first service to name it sets the bound); a request beyond it
        is answered at once with `ok=False`, error "busy: ...". A worker's handler must not
        touch state the loop mutates, except through `on_loop` or the module's own lock.

        A request of more than `max_request` bytes is answered at once with `ok=False`,
        error "request too large: ...", without being copied, and counted as malformed.
        """
        pool = None
        if worker is not None:
            if queue < 1:
                raise ValueError(f"queue must be at least 1, not {queue}")
            pool = self._workers.get(worker)
            if pool is None:
                pool = self._workers[worker] = _Worker(self.name, worker, queue)

        def on_query(query: zenoh.Query) -> None:
            size = len(query.payload) if query.payload is not None else 0
            if size > max_request:
                self._count_soon(
                    key, ValueError(f"request of {size} bytes exceeds the limit of {max_request}")
                )
                self._send_reply(
                    query,
                    key,
                    Reply(ok=False, error=f"request too large: {size} bytes (limit {max_request})"),
                )
                return
            data = query.payload.to_bytes() if query.payload is not None else b""

            def job() -> None:
                self._answer(query, key, data, handler, req_cls)

            if pool is None:
                self.loop.post(job)
            elif not pool.submit(
                job, lambda error: self._send_reply(query, key, Reply(ok=False, error=error))
            ):
                with self._lock:
                    self.busy[key] += 1
                error = f"busy: {key} has {len(pool)} requests waiting (limit {pool.limit}); try again later"
                self._send_reply(query, key, Reply(ok=False, error=error))

        self._declared.append(self.session.declare_queryable(key, on_query))

    def on_loop(self, fn: Callable[[], T], timeout: float = LOOP_WAIT) -> T:
        """Run `fn` on the loop and return its result (or raise its exception).

        How a worker's handler reads or changes state the loop owns (a snapshot of the world
        for the camera). Called anywhere but on one of this bus's workers (on the loop itself,
        or by a test calling a handler directly), it just calls `fn`.
        """
        if not self._on_worker():
            return fn()
        done = threading.Event()
        box: list[tuple[bool, Any]] = []

        def job() -> None:
            try:
                box.append((True, fn()))
            except Exception as exc:  # handed to the worker, which raises it in its handler
                box.append((False, exc))
            finally:
                done.set()

        self.loop.post(job)
        if not done.wait(timeout):
            raise Unavailable(
                f"{self.name}: the module's loop did not run the request within {timeout:.1f} s"
            )
        ok, value = box[0]
        if not ok:
            raise value
        result: T = value
        return result

    def _on_worker(self) -> bool:
        current = threading.current_thread()
        return any(w.thread is current for w in self._workers.values())

    def _answer(
        self, query: zenoh.Query, key: str, data: bytes, handler: Callable[[Any], Any], req_cls: type[Message]
    ) -> None:
        """Decode, run the handler and reply: on the loop, or on the service's worker."""
        try:
            req = decode(data, req_cls)
        except DecodeError as exc:
            if self._on_worker():
                self._count_soon(key, exc)
            else:
                self.count_malformed(key, exc)
            reply = Reply(ok=False, error=f"bad request: {exc}")
        else:
            try:
                result = handler(req.args if isinstance(req, Call) else req)
                if isinstance(result, Deferred):
                    result._bind(lambda r: self._send_reply(query, key, r))
                    return
                reply = result if isinstance(result, Reply) else Reply(ok=True, data=result)
            except ValueError as exc:
                reply = Reply(ok=False, error=str(exc))
            except (KeyError, TypeError) as exc:
                reply = Reply(ok=False, error=f"bad request: missing or ill-typed argument {exc}")
            except Exception as exc:  # reported to the caller, logged here
                log.exception("%s: service %s failed", self.name, key)
                reply = Reply(ok=False, error=f"internal error: {exc}")
        self._send_reply(query, key, reply)

    @staticmethod
    def _send_reply(query: zenoh.Query, key: str, reply: Reply) -> None:
        with query:
            query.reply(key, encode(reply))

    @overload
    def call(self, key: str, args: dict[str, Any] | Message | None = None, timeout: float = 2.0) -> Reply: ...

    @overload
    def call(self, key: str, args: dict[str, Any] | Message | None, timeout: float, cls: type[M]) -> M: ...

    def call(
        self,
        key: str,
        args: dict[str, Any] | Message | None = None,
        timeout: float = 2.0,
        cls: type[Message] = Reply,
    ) -> Message:
        """Blocking request/reply; raises `Unavailable` when nobody answers.

        A service zenoh knows no route to yet (this session just opened, or its module just
        started) is waited for, up to `ROUTE_WAIT` and `timeout`; one still without a route
        then is unavailable (nobody serves it), without waiting out a long timeout.
        """
        deadline = time.monotonic() + timeout
        if not self.wait_routable(key, min(timeout, ROUTE_WAIT), queryable=True):
            raise Unavailable(f"no route to {key} (service unavailable)")
        for data in self.get_raw(key, args, max(deadline - time.monotonic(), 0.05)):
            return decode(data, cls)
        raise Unavailable(f"no reply from {key} within {timeout:.1f} s (service unavailable)")

    def get_raw(
        self, key: str, args: dict[str, Any] | Message | None = None, timeout: float = 2.0
    ) -> list[bytes]:
        payload = None if args is None else encode(args if isinstance(args, Message) else Call(args=args))
        replies = self.session.get(key, payload=payload, timeout=timeout)
        return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]

    def get_raw_async(self, key: str, on_reply: Callable[[bytes, str], Any], timeout: float = 2.0) -> None:
        """Query `key` without arguments, not waiting: `on_reply(payload, key)` on the loop for
        each reply (a key expression with wildcards gets one per latched key it matches)."""
        post = self.loop.post

        def on_zreply(r: zenoh.Reply) -> None:
            if r.ok is not None:
                post(on_reply, r.ok.payload.to_bytes(), str(r.ok.key_expr))

        self.session.get(key, zenoh.handlers.Callback(on_zreply), timeout=timeout)

    def call_async(
        self,
        key: str,
        args: dict[str, Any] | Message,
        on_reply: Callable[[Reply | None], Any],
        timeout: float = 2.0,
    ) -> None:
        """Non-blocking request: `on_reply(reply)` runs on the loop; `None` means unavailable.

        Like `call`, a service without a known route is waited for (on the loop's timers, up to
        `ROUTE_WAIT` and `timeout`) before the request goes out."""
        payload = encode(args if isinstance(args, Message) else Call(args=args))
        if self.routable(key, queryable=True):
            self._get_async(key, payload, on_reply, timeout)
            return
        t0 = time.monotonic()

        def routed(ok: bool) -> None:
            left = timeout - (time.monotonic() - t0)
            if ok and left > 0:
                self._get_async(key, payload, on_reply, left)
            else:
                on_reply(None)

        self.when_routable(key, routed, min(timeout, ROUTE_WAIT), queryable=True)

    def _get_async(
        self,
        key: str,
        payload: bytes | None,
        on_reply: Callable[[Any], Any],
        timeout: float,
        cls: type[Message] = Reply,
    ) -> None:
        got: list[bytes] = []

        def on_zreply(r: zenoh.Reply) -> None:
            if r.ok is not None and not got:
                got.append(r.ok.payload.to_bytes())

        def on_done() -> None:
            self.loop.post(lambda: on_reply(self._decode_reply(key, got[0], cls) if got else None))

        self.session.get(key, zenoh.handlers.Callback(on_zreply, on_done), payload=payload, timeout=timeout)

    def _decode_reply(self, key: str, data: bytes, cls: type[M]) -> M | None:
        try:
            return decode(data, cls)
        except DecodeError as exc:
            self.count_malformed(key, exc)
            return None

    def get_latched(self, key: str, cls: type[M], timeout: float = 2.0) -> M:
        """The value latched on `key` (waiting for its route like `call`)."""
        deadline = time.monotonic() + timeout
        if self.wait_routable(key, min(timeout, ROUTE_WAIT), queryable=True):
            for data in self.get_raw(key, None, max(deadline - time.monotonic(), 0.05)):
                return decode(data, cls)
        raise Unavailable(f"no latched value on {key}")

    # ------------------------------------------------------------------ typed topics (tcx/topics.py)
    def send(self, topic: Topic[M], msg: M) -> None:
        """Publish `msg` on `topic`; a latched topic keeps answering late joiners with it."""
        if type(msg) is not topic.schema:
            raise TypeError(f"{topic.key} carries {topic.schema.__name__}, not {type(msg).__name__}")
        if "*" in topic.key:
            raise ValueError(f"{topic.key} is a family of topics: send on one of them (topic.of(...))")
        (self.latch if topic.latched else self.publish)(topic.key, msg)

    def on(
        self,
        topic: Topic[M],
        handler: Callable[[M, str], Any],
        latest: bool = False,
        max_payload: int = MAX_PAYLOAD,
    ) -> None:
        """`handler(msg, key)` on the loop for each message on `topic` that passes its schema
        (one that does not is counted and logged with its key, never handed to the handler)."""
        self.subscribe(topic.key, topic.schema, handler, latest, max_payload)

    def last(self, topic: Topic[M], timeout: float = 2.0) -> M:
        """The value latched on `topic` (raises `Unavailable` when nobody holds one)."""
        return self.get_latched(topic.key, topic.schema, timeout)

    def last_async(self, topic: Topic[M], on_value: Callable[[M | None], Any], timeout: float = 2.0) -> None:
        """The value latched on `topic`, to `on_value` on the loop; None when nobody holds one."""
        self._get_async(topic.key, None, on_value, timeout, topic.schema)

    # ------------------------------------------------------------------ liveliness
    def declare_alive(self, module: str) -> None:
        self._declared.append(self.session.liveliness().declare_token(keys.alive(module)))

    def alive_modules(self, timeout: float = 1.0) -> list[str]:
        replies = self.session.liveliness().get(keys.ALIVE_ALL, timeout=timeout)
        return sorted(str(r.ok.key_expr).rsplit("/", 1)[-1] for r in replies if r.ok is not None)

    def watch_alive(self, on_change: Callable[[str, bool], Any]) -> None:
        """`on_change(module, alive)` on the loop for every token appearing or vanishing."""

        def on_sample(sample: zenoh.Sample) -> None:
            name = str(sample.key_expr).rsplit("/", 1)[-1]
            up = sample.kind == zenoh.SampleKind.PUT
            self.loop.post(lambda: on_change(name, up))

        self._declared.append(
            self.session.liveliness().declare_subscriber(keys.ALIVE_ALL, on_sample, history=True)
        )

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """Undeclare everything, then close the session (DESIGN.md §3: never die on close).

        Requests still waiting for a worker are answered "unavailable" first; a handler that
        is running finishes on its daemon thread (its reply is lost with the session).
        """
        if self._closed:
            return
        self._closed = True
        with self._route_cv:
            routes = list(self._routes.values())
            self._routes.clear()
            self._route_cv.notify_all()  # a `wait_routable` elsewhere returns False
        for pool in self._workers.values():
            pool.stop()
        for route in routes:
            self._undeclare_route(route)
        for entity in reversed(self._declared + list(self._publishers.values())):
            try:
                entity.undeclare()
            except Exception:  # the session may already be gone
                pass
        try:
            self.session.close()
        except Exception:
            log.debug("%s: session close raised", self.name)

    @property
    def pid(self) -> int:
        return os.getpid()
