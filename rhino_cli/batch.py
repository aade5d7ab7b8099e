"""`rhino batch`: a campaign of isolated runs on dask, with a progress bar; `batch summarise`."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from rhino_cli.campaign.runs import VARIANT_ENV, RunSpec

DEFAULT_TIMEOUT = 1000.0  # wall s a run may take (fig-1-3-b takes about 40 s at x40)


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def parse_variant(text: str) -> tuple[str, dict[str, str]]:
    """`NAME[:KEY=VALUE,...]` → (name, env); only the keys of VARIANT_ENV may be set."""
    name, _, rest = text.partition(":")
    if not name or not name.replace("-", "").replace("_", "").isalnum():
        raise ValueError(f"a variant needs a name of letters, digits, - or _: {text!r}")
    env: dict[str, str] = {}
    for item in filter(None, (p.strip() for p in rest.split(","))):
        key, eq, value = item.partition("=")
        if not eq:
            raise ValueError(f"variant {name}: {item!r} is not KEY=VALUE")
        if key not in VARIANT_ENV:
            raise ValueError(f"variant {name}: {key} cannot be set (one of {', '.join(VARIANT_ENV)})")
        env[key] = value
    return name, env


def plan(args: argparse.Namespace, root: Path | None) -> list[RunSpec]:
    """The runs of a campaign: every scenario × variant × seed. Scenario files are checked first."""
    from world.scenario import ScenarioError, load_scenario

    if args.project and args.chaos:
        raise ValueError("--chaos kills modules of a running system: not with --project")
    variants = [parse_variant(v) for v in args.variant or ["default"]]
    if len({n for n, _ in variants}) != len(variants):
        raise ValueError("two variants of one name")
    specs: list[RunSpec] = []
    for path in args.scenarios:
        try:
            scenario = load_scenario(path)  # on the map its `map:` names
            text = Path(path).read_text()
        except (ScenarioError, OSError) as exc:
            raise ValueError(f"{path}: {exc}") from None
        for name, env in variants:
            for seed in args.seeds:
                specs.append(
                    RunSpec(
                        scenario=scenario.name,
                        text=text,
                        seed=seed,
                        variant=name,
                        env=env,
                        speed=args.speed,
                        project=args.project,
                        chaos=args.chaos,
                        timeout=args.timeout or DEFAULT_TIMEOUT,
                        root=str(root) if root else None,
                    )
                )
    if len({s.id for s in specs}) != len(specs):
        raise ValueError("two scenario files of one scenario name")
    return specs


def batch(args: argparse.Namespace) -> int:
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

    from rhino_cli.campaign.executor import done_ids, execute
    from rhino_cli.paths import run_dir

    out = Path(args.out or f"batch-{time.strftime('%Y%m%d-%H%M%S')}.jsonl")
    if out.exists() and not args.resume:
        _say(f"rhino batch: {out} exists: --resume to add to it, or another --out")
        return 2
    root = None if args.scheduler else run_dir() / "batch" / out.stem
    try:
        specs = plan(args, root)
    except ValueError as exc:
        _say(f"rhino batch: {exc}")
        return 2
    skip = done_ids(out) if args.resume else set()
    to_run = [s for s in specs if s.id not in skip]
    workers = args.workers or max(1, (os.cpu_count() or 2) // 2)
    where = args.scheduler or f"a local cluster of {workers} worker processes"
    _say(f"rhino batch: {len(to_run)} runs ({len(specs) - len(to_run)} already in {out}) on {where}")
    if not to_run:
        return 0
    failed = 0
    console = Console(stderr=True)
    with Progress(
        TextColumn("[bold]runs"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("{task.fields[failed]} failed"),
        TimeRemainingColumn(),
        console=console,
    ) as bar:
        task = bar.add_task("runs", total=len(to_run), failed=0)

        def on_result(result: dict[str, Any]) -> None:
            nonlocal failed
            failed += not result.get("ok")
            bar.update(task, advance=1, failed=failed)
            mark = "[green]ok[/green]" if result.get("ok") else f"[red]error[/red] {result.get('error')}"
            bar.console.print(f"  {result['id']}: {mark}", highlight=False)

        try:
            execute(to_run, out, workers=workers, scheduler=args.scheduler, on_result=on_result)
        except KeyboardInterrupt:
            _say(f"rhino batch: stopped; the finished runs are in {out} (--resume goes on)")
            return 130
        except OSError as exc:
            _say(f"rhino batch: cannot reach the cluster: {exc}")
            return 1
    _say(f"rhino batch: {len(to_run) - failed} ok, {failed} failed; see `rhino batch summarise {out}`")
    return 0 if not failed else 1


def summarise(files: list[str], by: str, plot_to: str | None) -> int:
    from rhino_cli.campaign import summary

    if not files:
        _say("rhino batch summarise: name a results file")
        return 2
    runs: list[dict[str, Any]] = []
    try:
        for f in files:
            runs += summary.load(Path(f))
    except summary.ResultsError as exc:
        _say(f"rhino batch summarise: {exc}")
        return 2
    gs = summary.groups(runs, by)
    summary.print_table(gs)
    if plot_to:
        summary.plot(gs, Path(plot_to))
        _say(f"wrote {plot_to}")
    return 0
