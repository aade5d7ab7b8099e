"""`rhino recording info FILE`: what a recording holds, as `mcap info` tells it (channels, counts, span)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("recording", help="inspect MCAP recordings made with --record")
    rsub = s.add_subparsers(dest="recording_command", required=True, metavar="COMMAND")
    info = rsub.add_parser("info", help="channels, message counts, duration of a recording")
    info.add_argument("file", help="the recording (its first part; later parts are read too)")
    info.add_argument("--json", action="store_true", help="print the summary as JSON")
    info.set_defaults(handler=show_info)


def show_info(args: argparse.Namespace) -> int:
    import json
    import sys

    from modules.recorder.recording import Recording, RecordingError

    try:
        info = Recording(args.file).info()
    except RecordingError as exc:
        print(f"rhino recording: {exc}", file=sys.stderr)
        return 2
    summary = {
        "files": [str(f) for f in info.files],
        "messages": info.messages,
        "start": info.start,
        "end": info.end,
        "duration": info.duration,
        "channels": [
            {"topic": t, "encoding": info.encodings[t], "schema": info.schemas[t], "messages": n}
            for t, n in sorted(info.counts.items())
        ],
        "truncated": info.truncated,
    }
    if args.json:
        print(json.dumps(summary, indent=2))
        return 0
    size = sum(f.stat().st_size for f in info.files)
    print(f"files:    {', '.join(summary['files'])} ({size / 1024 / 1024:.1f} MiB)")
    print(f"messages: {info.messages}")
    print(f"duration: {info.duration:.1f} sim s (from {info.start or 0.0:.1f} to {info.end or 0.0:.1f})")
    print(f"channels: {len(info.counts)}")
    width = max((len(t) for t in info.counts), default=10)
    for channel in summary["channels"]:
        schema = f" [{channel['schema']}]" if channel["schema"] else ""
        print(f"  {channel['topic']:<{width}}  {channel['messages']:>7} msgs  {channel['encoding']}{schema}")
    for problem in info.truncated:
        print(f"warning: {problem}", file=sys.stderr)
    return 0
