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
"""

from __future__ import annotations

import logging
import os
import re
import threading
import time
from collections import Counter, deque
from collections.abc import Callable
from typing import Any, TypeVar

import zenoh

from tcx import keys
from tcx.codec import DecodeError, decode, encode
from tcx.config import session_config
from tcx.loop import EventLoop
from tcx.messages import Call, Reply
from tcx.schema import Message, is_message

log = logging.getLogger(__name__)
M = TypeVar("M", bound=Message)
T = TypeVar("T")


WARM_UP = 1.0  # s after opening during which an empty reply may just mean "routes not known yet"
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
        self.session = zenoh.open(session_config(mode))
        self.malformed: Counter[str] = Counter()
        self._logged: set[tuple[str, str]] = set()
        self._publishers: dict[str, zenoh.Publisher] = {}
        self._declared: list[Any] = []
        self._latched: dict[str, bytes] = {}
        self._lock = threading.Lock()
        self._closed = False
        self._opened = time.monotonic()
        self._workers: dict[str, _Worker] = {}
        self.busy: Counter[str] = Counter()  # requests refused per service key because its worker was full

    # ------------------------------------------------------------------ publish
    def publish(self, key: str, msg: Message) -> None:
        self.publish_raw(key, encode(msg))

    def publish_raw(self, key: str, payload: bytes) -> None:
        pub = self._publishers.get(key)
        if pub is None:
            with self._lock:
                pub = self._publishers.get(key)
                if pub is None:
                    pub = self.session.declare_publisher(key)
                    self._publishers[key] = pub
        pub.put(payload)

    def latch(self, key: str, msg: Message) -> None:
        """Publish `msg` and keep answering queries on `key` with it (late joiners ask)."""
        payload = encode(msg)
        first = key not in self._latched
        self._latched[key] = payload
        if first:
            self._declared.append(
                self.session.declare_queryable(key, lambda q, k=key: self._answer_latched(q, k))
            )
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
        listener = pub.declare_matching_listener(
            lambda status: self.loop.post(lambda: on_change(status.matching))
        )
        self._declared.append(listener)
        return bool(pub.matching_status.matching)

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

        def on_sample(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
            size = len(sample.payload)
            if size > max_payload:
                self._count_soon(k, ValueError(f"payload of {size} bytes exceeds the limit of {max_payload}"))
                return
            data = sample.payload.to_bytes()
            job = lambda: self._deliver(data, k, cls, handler)  # noqa: E731
            if latest:
                self.loop.post_latest(("sub", k), job)
            else:
                self.loop.post(job)

        self._declared.append(self.session.declare_subscriber(key, on_sample))

    def _deliver(self, data: bytes, key: str, cls: type[M], handler: Callable[[M, str], Any]) -> None:
        try:
            msg = decode(data, cls)
        except DecodeError as exc:
            self.count_malformed(key, exc)
            return
        try:
            handler(msg, key)
        except ValueError as exc:
            # The message passed its schema but its values are bad input (an unknown colour):
            # the sender's fault, not a bug here, so no traceback per message. Other errors
            # propagate to the loop, which counts them in `errors` and logs the traceback.
            self.count_malformed(key, exc, "message refused by its handler")

    def count_malformed(self, key: str, exc: Exception, what: str = "dropped malformed message") -> None:
        """Count a bad message on `key`; log it once per key and kind of error (on the loop)."""
        self.malformed[key] += 1
        sig = (key, f"{what}/{_kind(exc)}")
        if sig not in self._logged and len(self._logged) < MAX_LOGGED:
            self._logged.add(sig)
            log.warning("%s: %s on %s: %s", self.name, what, key, exc)

    def _count_soon(self, key: str, exc: Exception) -> None:
        """`count_malformed` from a zenoh or worker thread: the counters belong to the loop."""
        self.loop.post(lambda: self.count_malformed(key, exc))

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
        return value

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
            except Exception as exc:  # noqa: BLE001 - reported to the caller, logged here
                log.exception("%s: service %s failed", self.name, key)
                reply = Reply(ok=False, error=f"internal error: {exc}")
        self._send_reply(query, key, reply)

    @staticmethod
    def _send_reply(query: zenoh.Query, key: str, reply: Reply) -> None:
        with query:
            query.reply(key, encode(reply))

    def call(
        self,
        key: str,
        args: dict[str, Any] | Message | None = None,
        timeout: float = 2.0,
        cls: type[M] = Reply,
    ) -> M:  # type: ignore[assignment]
        """Blocking request/reply; raises `Unavailable` when nobody answers.

        A session that has just opened may not know the routes to queryables yet (an empty
        answer comes back at once); during its first second it asks again before giving up.
        """
        deadline = time.monotonic() + timeout
        while True:
            for data in self.get_raw(key, args, max(deadline - time.monotonic(), 0.05)):
                return decode(data, cls)
            if time.monotonic() - self._opened > WARM_UP or time.monotonic() >= deadline:
                raise Unavailable(f"no reply from {key} within {timeout:.1f} s (service unavailable)")
            time.sleep(0.05)  # waiting for zenoh's routing to converge, not for plan time

    def get_raw(
        self, key: str, args: dict[str, Any] | Message | None = None, timeout: float = 2.0
    ) -> list[bytes]:
        payload = None if args is None else encode(args if is_message(args) else Call(args=args))
        replies = self.session.get(key, payload=payload, timeout=timeout)
        return [r.ok.payload.to_bytes() for r in replies if r.ok is not None]

    def call_async(
        self,
        key: str,
        args: dict[str, Any] | Message,
        on_reply: Callable[[Reply | None], Any],
        timeout: float = 2.0,
    ) -> None:
        """Non-blocking request: `on_reply(reply)` runs on the loop; `None` means unavailable."""
        got: list[bytes] = []

        def on_zreply(r: zenoh.Reply) -> None:
            if r.ok is not None and not got:
                got.append(r.ok.payload.to_bytes())

        def on_done() -> None:
            self.loop.post(lambda: on_reply(self._decode_reply(key, got[0]) if got else None))

        payload = encode(args if is_message(args) else Call(args=args))
        self.session.get(key, zenoh.handlers.Callback(on_zreply, on_done), payload=payload, timeout=timeout)

    def _decode_reply(self, key: str, data: bytes) -> Reply | None:
        try:
            return decode(data, Reply)
        except DecodeError as exc:
            self.count_malformed(key, exc)
            return None

    def get_latched(self, key: str, cls: type[M], timeout: float = 2.0) -> M:
        for data in self.get_raw(key, None, timeout):
            return decode(data, cls)
        raise Unavailable(f"no latched value on {key}")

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
        for pool in self._workers.values():
            pool.stop()
        for entity in reversed(self._declared + list(self._publishers.values())):
            try:
                entity.undeclare()
            except Exception:  # noqa: BLE001 - the session may already be gone
                pass
        try:
            self.session.close()
        except Exception:  # noqa: BLE001
            log.debug("%s: session close raised", self.name)

    @property
    def pid(self) -> int:
        return os.getpid()
