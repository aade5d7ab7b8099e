"""`python -m tcx.host REGISTRY`: host many modules in one process (`rhino up --inproc`, fast tests).

REGISTRY names a Python module whose `HOSTED` maps module names to "package.module:Class"
(`modules.registry`); the host imports each class by name, so tcx depends on no module.
Each module keeps its own zenoh session, liveliness token and event-loop thread, so on the
bus it looks exactly like its own process; only a crash takes all of them down together.
"""

from __future__ import annotations

import importlib
import logging
import os
import signal
import sys
import threading

from tcx.bus import Bus
from tcx.config import run_dir
from tcx.loop import EventLoop
from tcx.module import SHUTDOWN_GRACE, Module
from tcx.process import die_with_parent, remove_pid_file, write_pid_file


def hosted_classes(registry: str) -> dict[str, type[Module]]:
    """Name → module class of every module `registry.HOSTED` lists, in its order."""
    entries: dict[str, str] = importlib.import_module(registry).HOSTED
    out: dict[str, type[Module]] = {}
    for name, entry in entries.items():
        path, _, cls = entry.partition(":")
        out[name] = getattr(importlib.import_module(path), cls)
    return out


def main(argv: list[str] | None = None) -> None:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        raise SystemExit("usage: python -m tcx.host REGISTRY (e.g. modules.registry)")
    logging.basicConfig(
        level=os.environ.get("RHINO_LOG_LEVEL", "INFO"),
        format="%(asctime)s inproc %(levelname)s %(message)s",
        stream=sys.stderr,
    )
    die_with_parent()
    pid_file = write_pid_file(run_dir(), "inproc") if os.environ.get("SUPERVISOR_ENABLED") else None
    modules: list[Module] = []
    threads: list[threading.Thread] = []
    done = threading.Event()
    failed: list[str] = []

    def run_loop(mod: Module) -> None:
        mod.loop.run()
        if not done.is_set():  # a hosted module failed (`Module.fail`): the whole host ends
            failed.append(mod.name)
            done.set()

    for name, cls in hosted_classes(args[0]).items():
        mod = cls(Bus(name, EventLoop(name)))
        mod.start()
        modules.append(mod)
        th = threading.Thread(target=run_loop, args=(mod,), name=name, daemon=True)
        th.start()
        threads.append(th)
    signal.signal(signal.SIGTERM, lambda *_: done.set())
    signal.signal(signal.SIGINT, lambda *_: done.set())
    logging.info("hosting %d modules (pid %d)", len(modules), os.getpid())
    done.wait()
    code = 1 if failed else 0
    guard = threading.Timer(SHUTDOWN_GRACE, lambda: os._exit(code))
    guard.daemon = True
    guard.start()
    for mod in modules:
        mod.stop()
    for th in threads:
        th.join(timeout=0.5)
    for mod in modules:
        mod.close()
    if failed:
        logging.error("hosted module failed: %s", ", ".join(failed))
    logging.shutdown()
    if pid_file is not None:
        remove_pid_file(pid_file)
    os._exit(code)  # not through Python's finalization (see tcx.module._exit)


if __name__ == "__main__":
    main()
