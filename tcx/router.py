"""The loopback zenoh router: started first, so peers find each other without multicast.

`python -m tcx.router` opens a zenoh session in router mode on `RHINO_ROUTER`
(default tcp/127.0.0.1:7447) and keeps it open until SIGTERM/SIGINT.
"""

from __future__ import annotations

import logging
import signal
import threading

import zenoh

from tcx.config import router_endpoint, session_config


def main() -> None:
    logging.basicConfig(level=logging.INFO, format="%(asctime)s router %(levelname)s %(message)s")
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *_: stop.set())
    signal.signal(signal.SIGINT, lambda *_: stop.set())
    session = zenoh.open(session_config("router"))
    logging.info("zenoh router listening on %s", router_endpoint())
    stop.wait()
    try:
        session.close()
    except Exception:  # noqa: BLE001 - exiting anyway
        pass


if __name__ == "__main__":
    main()
