"""`Bus`: one zenoh session per process, with typed pub/sub, request/reply and latched state.

Every callback that zenoh runs on its own threads only hands the raw sample to the owning
`EventLoop`; decoding, validation and the module's handler run there. A payload that fails to
decode is counted per key, logged once per key and kind of error, and dropped.
"""

from __future__ import annotations

import logging
import os
import threading
import time
from collections import Counter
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


WARM_UP = 1.0  # s after opening during which an empty reply may just mean "routes not known yet"


class Deferred:
    """Returned by a service handler that answers later (e.g. after asking another module)."""

    def __init__(self) -> None:
        self._send: Callable[[Reply], None] | None = None
        self._early: Reply | None = None

    def resolve(self, data: Any = None) -> None:
        self._deliver(data if isinstance(data, Reply) else Reply(ok=True, data=data))

    def reject(self, error: str) -> None:
        self._deliver(Reply(ok=False, error=error))

    def _deliver(self, reply: Reply) -> None:
        if self._send is None:
            self._early = reply
        else:
            send, self._send = self._send, None
            send(reply)

    def _bind(self, send: Callable[[Reply], None]) -> None:
        if self._early is not None:
            send(self._early)
        else:
            self._send = send


class Unavailable(RuntimeError):
    """A request that no server answered (no server, or it did not reply in time)."""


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
        self, key: str, cls: type[M], handler: Callable[[M, str], Any], latest: bool = False
    ) -> None:
        """Call `handler(msg, key)` on the loop for each valid sample on `key`.

        `latest=True` is a ring channel per concrete key: the newest sample wins (sensors);
        otherwise a FIFO (commands, events).
        """

        def on_sample(sample: zenoh.Sample) -> None:
            k = str(sample.key_expr)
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
        handler(msg, key)

    def count_malformed(self, key: str, exc: Exception) -> None:
        self.malformed[key] += 1
        sig = (key, str(exc).split(":")[0])
        if sig not in self._logged:
            self._logged.add(sig)
            log.warning("%s: dropped malformed message on %s: %s", self.name, key, exc)

    # ------------------------------------------------------------------ services
    def serve(
        self, key: str, handler: Callable[[dict[str, Any]], Any], req_cls: type[Message] = Call
    ) -> None:
        """Answer queries on `key`; `handler(args)` runs on the loop and returns the reply data.

        A handler that raises `ValueError` (bad request) or any other error gets an
        `ok=False` reply with the message, so the caller learns why instead of timing out.
        """

        def on_query(query: zenoh.Query) -> None:
            data = query.payload.to_bytes() if query.payload is not None else b""
            self.loop.post(lambda: self._answer(query, key, data, handler, req_cls))

        self._declared.append(self.session.declare_queryable(key, on_query))

    def _answer(
        self, query: zenoh.Query, key: str, data: bytes, handler: Callable[[Any], Any], req_cls: type[Message]
    ) -> None:
        try:
            req = decode(data, req_cls)
        except DecodeError as exc:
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
        """Undeclare everything, then close the session (DESIGN.md §3: never die on close)."""
        if self._closed:
            return
        self._closed = True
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
