"""`python -m rhino_cli.inproc`: host every functional module in one process, for fast tests.

Each module keeps its own zenoh session, liveliness token and event-loop thread, so on the
bus it looks exactly like its own process; only a crash takes all of them down together.
"""

from __future__ import annotations

import logging
import os
import signal
import sys
import threading

from rhino_cli.registry import MODULES, module_class
from tcx.bus import Bus
from tcx.loop import EventLoop
from tcx.module import SHUTDOWN_GRACE, Module


def main() -> None:
    logging.basicConfig(
        level=os.environ.get("RHINO_LOG_LEVEL", "INFO"),
        format="%(asctime)s inproc %(levelname)s %(message)s",
        stream=sys.stderr,
    )
    modules: list[Module] = []
    threads: list[threading.Thread] = []
    for name in MODULES:
        mod = module_class(name)(Bus(name, EventLoop(name)))
        mod.start()
        modules.append(mod)
        th = threading.Thread(target=mod.loop.run, name=name, daemon=True)
        th.start()
        threads.append(th)
    done = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    logging.info("hosting %d modules (pid %d)", len(modules), os.getpid())
    done.wait()
    guard = threading.Timer(SHUTDOWN_GRACE, lambda: os._exit(0))
    guard.daemon = True
    guard.start()
    for mod in modules:
        mod.stop()
    for th in threads:
        th.join(timeout=0.5)
    for mod in modules:
        mod.close()


if __name__ == "__main__":
    main()
