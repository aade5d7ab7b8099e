"""`rhino report SOURCE`: its parser and handler; the work is `rhino_cli.report`'s (imported when it
runs: matplotlib and the MCAP reader are slow to import)."""

from __future__ import annotations

import argparse
import sys


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser(
        "report",
        help="a run report (one HTML file with pictures) from a recording or a result JSON",
        description="Draw a run: the map with the true and the estimated path, doors that moved, "
        "collisions and hand-overs; a Gantt chart of the requests; the localization error and "
        "ambiguity; module restarts — and a summary table. SOURCE is an MCAP recording "
        "(rhino run --record FILE) or the JSON of rhino run --json (which has no paths: its report "
        "shows the requests, module restarts and totals).",
    )
    s.add_argument("source", metavar="SOURCE", help="an MCAP recording or a run result JSON")
    s.add_argument(
        "-o", "--output", default="report.html", metavar="FILE", help="the HTML (default report.html)"
    )
    s.add_argument("--png", metavar="FILE", help="also write the figure (all panels in one image) as PNG")
    s.set_defaults(handler=report)


def report(args: argparse.Namespace) -> int:
    from pathlib import Path

    from rhino_cli.report import ReportError, build_report

    try:
        summary = build_report(Path(args.source), Path(args.output), Path(args.png) if args.png else None)
    except ReportError as exc:
        print(f"rhino report: {exc}", file=sys.stderr)
        return 2
    for label, value in summary.rows():
        print(f"{label + ':':20s} {value}")
    print(f"written: {args.output}" + (f" and {args.png}" if args.png else ""))
    for problem in summary.truncated:  # the report is written, of what was readable
        print(f"rhino report: {problem}: the report shows what was readable", file=sys.stderr)
    return 2 if summary.truncated else 0
