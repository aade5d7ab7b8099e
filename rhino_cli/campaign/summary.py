"""What a campaign's results file says: per scenario (and variant) success, tour durations,
collisions and restarts, as a table and a matplotlib figure.

A run that appears twice (run again after an error) counts once, with its last result.
"""

from __future__ import annotations

import json
import statistics
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

BY = ("scenario", "variant", "both")


class ResultsError(ValueError):
    """The results file cannot be read."""


def load(path: Path) -> list[dict[str, Any]]:
    try:
        lines = path.read_text().splitlines()
    except OSError as exc:
        raise ResultsError(f"cannot read {path}: {exc.strerror}") from None
    latest: dict[str, dict[str, Any]] = {}
    bad = 0
    for line in lines:
        if not line.strip():
            continue
        try:
            run = json.loads(line)
            latest[str(run["id"])] = run
        except (json.JSONDecodeError, KeyError, TypeError):
            bad += 1
    if not latest:
        raise ResultsError(f"{path} holds no results" + (f" ({bad} unreadable lines)" if bad else ""))
    return list(latest.values())


def figures(run: dict[str, Any]) -> dict[str, Any]:
    """The numbers of one run, from the system's result or the projection's."""
    if run.get("project"):
        p = run.get("projected") or {}
        return {
            "requests": p.get("requests", 0),
            "delivered": p.get("delivered", 0),
            "duration": p.get("tour_time"),
            "collisions": 0,
            "restarts": 0,
        }
    reqs = run.get("requests") or []
    restarts = ((run.get("modules") or {}).get("restarts")) or {}
    return {
        "requests": len(reqs),
        "delivered": sum(r.get("status") == "delivered" for r in reqs),
        "duration": run.get("sim_time"),
        "collisions": ((run.get("robot") or {}).get("collisions")) or 0,
        "restarts": sum(restarts.values()),
    }


@dataclass
class Group:
    name: str
    runs: int = 0
    failed: int = 0  # runs that ended in an error (no figures)
    requests: int = 0
    delivered: int = 0
    durations: list[float] = field(default_factory=list)
    collisions: int = 0
    restarts: int = 0

    def add(self, run: dict[str, Any]) -> None:
        self.runs += 1
        if not run.get("ok"):
            self.failed += 1
            return
        f = figures(run)
        self.requests += f["requests"]
        self.delivered += f["delivered"]
        if f["duration"] is not None:
            self.durations.append(float(f["duration"]))
        self.collisions += f["collisions"]
        self.restarts += f["restarts"]

    @property
    def success(self) -> float:
        return self.delivered / self.requests if self.requests else 0.0


def group_name(run: dict[str, Any], by: str) -> str:
    scenario = str(run.get("scenario")) + (" (projected)" if run.get("project") else "")
    if by == "scenario":
        return scenario
    if by == "variant":
        return str(run.get("variant"))
    return f"{scenario} / {run.get('variant')}"


def groups(runs: Iterable[dict[str, Any]], by: str = "both") -> list[Group]:
    if by not in BY:
        raise ValueError(f"--by must be one of {', '.join(BY)}, not {by!r}")
    out: dict[str, Group] = {}
    for run in runs:
        name = group_name(run, by)
        out.setdefault(name, Group(name)).add(run)
    return [out[k] for k in sorted(out)]


def print_table(gs: list[Group]) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title="campaign summary")
    for col in (
        "group",
        "runs",
        "errors",
        "success",
        "duration mean",
        "std",
        "min",
        "max",
        "collisions",
        "restarts",
    ):
        table.add_column(col, justify="left" if col == "group" else "right")
    for g in gs:
        d = g.durations
        table.add_row(
            g.name,
            str(g.runs),
            str(g.failed),
            f"{g.delivered}/{g.requests} = {g.success:.1%}",
            f"{statistics.mean(d):.1f}" if d else "-",
            f"{statistics.stdev(d):.1f}" if len(d) > 1 else "-",
            f"{min(d):.1f}" if d else "-",
            f"{max(d):.1f}" if d else "-",
            str(g.collisions),
            str(g.restarts),
        )
    Console(width=max(Console().width, 140)).print(table)


def plot(gs: list[Group], out: Path) -> None:
    """Tour durations per group (box plots) and success rates (bars), to a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(max(8, 1.6 * len(gs) + 4), 4.5))
    names = [g.name for g in gs]
    ax1.boxplot([g.durations or [float("nan")] for g in gs], showmeans=True)
    ax1.set_xticks(range(1, len(gs) + 1), names, rotation=30, ha="right", fontsize=8)
    ax1.set_ylabel("tour duration (sim s)")
    ax1.set_title("durations")
    ax2.bar(range(len(gs)), [100 * g.success for g in gs], color="tab:green")
    ax2.set_xticks(range(len(gs)), names, rotation=30, ha="right", fontsize=8)
    ax2.set_ylim(0, 105)
    ax2.set_ylabel("requests delivered (%)")
    ax2.set_title("success")
    for i, g in enumerate(gs):
        ax2.text(i, 100 * g.success + 1, f"{g.delivered}/{g.requests}", ha="center", fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=100)
    plt.close(fig)
