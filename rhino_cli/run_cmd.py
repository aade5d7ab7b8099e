"""`rhino run SCENARIO`: its parser and handler; the work is `rhino_cli.run`'s (imported when it runs)."""

from __future__ import annotations

import argparse
from typing import Any

from rhino_cli.argtypes import positive


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    s = sub.add_parser("run", help="run a scenario headless to its end and print the result")
    s.add_argument("scenario")
    s.add_argument("--speed", type=positive, help="sim seconds per wall second (default: the scenario's)")
    s.add_argument("--seed", type=int)
    s.add_argument("--json", action="store_true", help="print only the result JSON on stdout")
    s.add_argument("--inproc", action="store_true", help="host all modules in one process")
    s.add_argument("--secure", action="store_true", help="on the secure bus, as `rhino up --secure`")
    s.add_argument(
        "--no-strategic",
        action="store_true",
        help="the SRC without its strategic adaptation methods (no PPSD): situation-based scheduling",
    )
    plans = s.add_mutually_exclusive_group()
    plans.add_argument("--plans", metavar="FILE", help="plan library of learned navigation plans to use")
    plans.add_argument(
        "--no-learned", action="store_true", help="the default navigation plans only (no learned SRNPs)"
    )
    s.add_argument("--record", metavar="FILE", help="record the bus to this MCAP file")
    s.add_argument("--report", metavar="FILE", help="write a run report at the end (HTML; PNG by the name)")
    s.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    import os
    import sys

    from rhino_cli.run import run as run_scenario

    if args.no_strategic:  # read by `launch.up`, as `rhino batch` variants set RHINO_SRC_ADAPTIVE
        os.environ["RHINO_SRC_STRATEGIC"] = "false"
    if args.no_learned:
        os.environ["RHINO_SRC_PLANS"] = "none"
    elif args.plans:
        from pathlib import Path

        if not Path(args.plans).is_file():
            print(f"rhino run: no plan library {args.plans}", file=sys.stderr)
            return 2
        os.environ["RHINO_SRC_PLANS"] = args.plans
    if args.record:
        os.environ["RHINO_RECORD"] = args.record
    result: dict[str, Any] = {}
    code = run_scenario(args.scenario, args.speed, args.json, args.seed, args.inproc, result, args.secure)
    if not args.report or not result:  # no report asked for, or the scenario did not load
        return code
    return _report(args, result, code)


def _report(args: argparse.Namespace, result: dict[str, Any], code: int) -> int:
    """The report of the run just ended — the system is down, so its recording is finished —
    from the recording if there is one, else from the result. A FILE named .png is the figure,
    with the HTML beside it. A report that cannot be written fails a run that succeeded."""
    import sys
    from pathlib import Path

    from rhino_cli.report import ReportError, build_report, report_result

    out = Path(args.report)
    html, png = (out.with_suffix(".html"), out) if out.suffix.lower() == ".png" else (out, None)
    try:
        if args.record:
            summary = build_report(Path(args.record), html, png, name=result["scenario"])
        else:
            summary = report_result(result, html, png)
    except ReportError as exc:
        print(f"rhino run: report: {exc}", file=sys.stderr)
        return code or 2
    written = f"{html} and {png}" if png else str(html)
    print(f"report: {written} ({summary.brief()})", file=sys.stderr)
    for problem in summary.truncated:
        print(f"report: {problem}: the report shows what was readable", file=sys.stderr)
    return code
