"""A short-lived bus connection for command-line tools, its loop on a background thread."""

from __future__ import annotations

import threading
from types import TracebackType

from tcx.bus import Bus
from tcx.loop import EventLoop


class BusClient:
    def __init__(self, name: str) -> None:
        self.bus = Bus(name, EventLoop(name))
        self._thread = threading.Thread(target=self.bus.loop.run, name=name, daemon=True)
        self._thread.start()

    def __enter__(self) -> BusClient:
        return self

    def __exit__(self, *_exc: type[BaseException] | BaseException | TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        self.bus.loop.stop()
        self._thread.join(timeout=1.0)
        self.bus.close()
