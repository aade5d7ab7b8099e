"""Zenoh session configuration, and where a system keeps its files at run time.

Default: peer mode, multicast scouting off, listening on a loopback port of the OS's choice
and connecting to the loopback router (`RHINO_ROUTER`, default tcp/127.0.0.1:7447), so CI and
a laptop need nothing else. `RHINO_ZENOH_CONFIG` names a json5 file (see deploy/zenoh/) for
other topologies, e.g. modules on several hosts.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import zenoh

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
# zenoh 1.x puts every message over 3 KB into a 16 MiB shared-memory pool of its sender (lazily,
# per process), and a receiver keeps a dead sender's segment mapped: colli's RSS grew 16 MiB each
# time the planner was restarted. The messages that big here (plans, maps, images) are few a
# second, so the copies TCP costs are cheap; the pools and their growth under restarts are not.
SHARED_MEMORY = {"enabled": False}
PROJECT_ROOT = Path(__file__).resolve().parent.parent


def run_dir() -> Path:
    """The run directory of this system (logs, supervisor socket, pid files, Maildirs, the SRC's
    journal and trace): `RHINO_RUN_DIR`, or ./run of the project."""
    return Path(os.environ.get("RHINO_RUN_DIR") or PROJECT_ROOT / "run").resolve()


def data_dir() -> Path:
    """Where what the robot learned is kept across runs (the plan library of learned navigation
    plans, the revision rules' success counts): `RHINO_DATA_DIR`, or ./data of the project."""
    return Path(os.environ.get("RHINO_DATA_DIR") or PROJECT_ROOT / "data").resolve()


def router_endpoint() -> str:
    return os.environ.get("RHINO_ROUTER", DEFAULT_ROUTER)


def session_config(mode: str = "peer") -> zenoh.Config:
    path = os.environ.get("RHINO_ZENOH_CONFIG")
    if path and mode == "peer":
        return zenoh.Config.from_file(path)
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("transport/shared_memory", json.dumps(SHARED_MEMORY))
    if mode == "router":
        cfg.insert_json5("listen/endpoints", json.dumps([router_endpoint()]))
    else:
        cfg.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
        cfg.insert_json5("connect/endpoints", json.dumps([router_endpoint()]))
    return cfg
