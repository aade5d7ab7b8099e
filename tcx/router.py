"""The loopback zenoh router: started first, so peers find each other without multicast.

`python -m tcx.router` opens a zenoh session in router mode on `RHINO_ROUTER`
(default tcp/127.0.0.1:7447; under `rhino up --secure` the TLS router of the run directory's
secure bus, `tcx.secure_run`) and keeps it open until SIGTERM/SIGINT. supervisord restarts it
when it dies; the peers reconnect to it by themselves (zenoh retries its connect endpoints),
so a module restarted afterwards can join again.
"""

from __future__ import annotations

import logging
import os
import signal
import threading

import zenoh

from tcx.config import router_endpoint, run_dir
from tcx.process import die_with_parent, remove_pid_file, write_pid_file
from tcx.secure_run import session_config


def main() -> None:
    die_with_parent()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s router %(levelname)s %(message)s")
    pid_file = write_pid_file(run_dir(), "router") if os.environ.get("SUPERVISOR_ENABLED") else None
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    session = zenoh.open(session_config("router", "router"))
    logging.info("zenoh router listening on %s", router_endpoint())
    stop.wait()
    try:
        session.close()
    except Exception:  # exiting anyway
        pass
    if pid_file is not None:
        remove_pid_file(pid_file)


if __name__ == "__main__":
    main()
