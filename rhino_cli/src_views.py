"""`rhino trace | fluents | plan [--json]`: what the running SRC believes and does."""

from __future__ import annotations

import json
import sys

from rhino_cli.client import BusClient
from tcx import keys
from tcx.bus import Unavailable


def show(what: str, as_json: bool) -> int:
    with BusClient(f"rhino-{what}") as client:
        try:
            reply = client.bus.call(keys.srv("src_agent", what), {}, timeout=3.0)
        except Unavailable as exc:
            print(f"rhino {what}: {exc} (is the system up?)", file=sys.stderr)
            return 1
    if not reply.ok:
        print(f"rhino {what}: {reply.error}", file=sys.stderr)
        return 1
    data = reply.data
    if as_json:
        print(json.dumps(data, indent=2))
    elif what in ("plan", "tasks"):
        print(data)
    elif what == "fluents":
        for name in sorted(data):
            print(f"{name:32s} {data[name]}")
    else:
        for e in data:
            rest = {k: v for k, v in e.items() if k not in ("t", "wall", "kind")}
            print(f"t={e['t']:8.1f}  {e['kind']:18s} {json.dumps(rest)[:140]}")
    return 0
