"""`rhino foxglove [--port 8765] [--host 127.0.0.1]`: its parser and handler; the server is
`rhino_cli.foxglove_server`'s (the Foxglove SDK, an optional extra, and zenoh: imported when it runs)."""

from __future__ import annotations

import argparse
import sys

from rhino_cli.argtypes import port

MISSING = "rhino foxglove needs the optional extra: pip install 'rhino-src[foxglove]'"


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("foxglove", help="serve the bus (live or a replay) to the Foxglove app")
    s.add_argument("--port", type=port, default=8765, help="WebSocket port (default 8765, Foxglove's)")
    s.add_argument("--host", default="127.0.0.1", help="address to listen on (default 127.0.0.1)")
    s.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import importlib.util

    if importlib.util.find_spec("foxglove") is None:
        print(MISSING, file=sys.stderr)
        return 2
    from rhino_cli.foxglove_server import serve

    return serve(args.host, args.port)
