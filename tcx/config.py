"""Zenoh session configuration.

Default: peer mode, multicast scouting off, listening on a loopback port of the OS's choice
and connecting to the loopback router (`RHINO_ROUTER`, default tcp/127.0.0.1:7447), so CI and
a laptop need nothing else. `RHINO_ZENOH_CONFIG` names a json5 file (see deploy/zenoh/) for
other topologies, e.g. modules on several hosts.
"""

from __future__ import annotations

import json
import os

import zenoh

DEFAULT_ROUTER = "tcp/127.0.0.1:7447"


def router_endpoint() -> str:
    return os.environ.get("RHINO_ROUTER", DEFAULT_ROUTER)


def session_config(mode: str = "peer") -> zenoh.Config:
    path = os.environ.get("RHINO_ZENOH_CONFIG")
    if path and mode == "peer":
        return zenoh.Config.from_file(path)
    cfg = zenoh.Config()
    cfg.insert_json5("mode", json.dumps(mode))
    cfg.insert_json5("scouting/multicast/enabled", "false")
    if mode == "router":
        cfg.insert_json5("listen/endpoints", json.dumps([router_endpoint()]))
    else:
        cfg.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
        cfg.insert_json5("connect/endpoints", json.dumps([router_endpoint()]))
    return cfg
