"""Sampling-based projection of a scenario's plan (book §4.4.4): what `rhino project` prints.

`project_scenario` builds the courier's belief at the scenario's start — the requests known at
t = 0, the robot at its start pose, no door seen (the map's priors) — and never reads the
scenario's scripted doors or later events, which the robot cannot know. It projects N
execution scenarios of that plan and summarises them: per request the probability it is
delivered within the horizon and the distribution of its delivery time, the probability of
every flaw, and the delivery orders with their probabilities.
"""

from __future__ import annotations

import random
import statistics
import time
from collections.abc import Callable
from typing import Any

from src_agent.courier import Courier
from src_agent.knowledge import MapKnowledge
from src_agent.projection.belief import BeliefState, Sample
from src_agent.projection.calibration import Calibration
from src_agent.projection.projector import HORIZON, ExecutionScenario, collected_per_scenario, project
from src_agent.projection.routes import Unreachable, routes_for
from src_agent.rpl import Interpreter, VirtualClock
from src_agent.snapshot import CourierSnapshot

MAX_N = 100_000
MAX_HORIZON = 24 * 3600.0


class CannotProject(ValueError):
    """The scenario asks for something the projector cannot model (named in the message)."""


def start_snapshot(scenario: Any, km: MapKnowledge) -> CourierSnapshot:
    """The courier's belief at t = 0 of a loaded `world.scenario.Scenario`."""
    items = {i.id: i for i in scenario.items}
    ip = Interpreter(VirtualClock(), seed=0)
    courier = Courier(ip, km, lambda kind, **d: None)
    x, y, theta = scenario.robot.pose if scenario.robot.pose is not None else (None, None, None)
    if x is None:
        raise CannotProject("the scenario's robot has no start pose")
    ip.fluents["ROBOT-X"].set(float(x))
    ip.fluents["ROBOT-Y"].set(float(y))
    known = 0
    for ev in scenario.events:
        trigger = type(ev.trigger).__name__
        if ev.kind == "request" and trigger == "AtTime" and float(ev.trigger.t) == 0.0:
            a = ev.action
            if a.item not in items:
                raise CannotProject(f"request for item {a.item!r}: the scenario has no such item")
            args = {
                "item": a.item,
                "to": a.to,
                "at": items[a.item].at,
                "from": a.sender,
                "deadline": a.deadline,
            }
            r = courier.add_request({k: v for k, v in args.items() if v is not None})
            if r.status == "rejected":
                raise CannotProject(f"request for {a.item!r} to {a.to!r}: {r.reason}")
            known += 1
        elif ev.kind == "mail" and trigger == "AtTime" and float(ev.trigger.t) == 0.0:
            raise CannotProject(
                f"event {ev.index + 1} (line {ev.line}): a request by mail — the projector starts from "
                "requests the robot has understood; give it as a `request:` event"
            )
    if not known:
        raise CannotProject("no request is known at t = 0: nothing to project")
    snap = courier.snapshot()
    routes = routes_for(km.name)
    for r in snap.requests:
        for place in (r.at, r.to):
            p = km.place(place)
            try:
                routes.route((float(x), float(y)), (p.x, p.y), frozenset())
            except Unreachable:
                raise CannotProject(
                    f"place {place!r} of request {r.id} cannot be reached from the start"
                ) from None
    return snap


def outcome(es: ExecutionScenario, start: float) -> dict[str, Any]:
    """What the summary needs of one projected scenario (plain data: it crosses processes)."""
    delivers = es.timeline.occurs("deliver")
    return {
        "weight": es.sample.weight,
        "order": [e.data["request"] for e in delivers],
        "delivered": {e.data["request"]: e.t - start for e in delivers},
        "flaws": sorted({(f.kind, f.requests) for f in es.flaws}),
        "events": len(es.timeline),
        "finish": es.finish - start,
    }


def project_samples(
    snap: CourierSnapshot,
    km: MapKnowledge,
    samples: list[Sample],
    horizon: float = HORIZON,
    calibration: Calibration | None = None,
    keep: list[ExecutionScenario] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """The outcomes of projecting `samples` from the belief `snap` (`keep` collects the
    execution scenarios themselves; `progress(done, total)` is told as they go)."""
    out = []
    with collected_per_scenario() as collect:
        for i, sample in enumerate(samples):
            if progress is not None:
                progress(i, len(samples))
            es = project(snap, km, sample, horizon=horizon, calibration=calibration)
            out.append(outcome(es, snap.now))
            if keep is not None:
                keep.append(es)
            else:
                es.discard()
            del es  # the scenario is garbage now (unless kept): collect it while it is young
            collect()
    return out


def draw_samples(snap: CourierSnapshot, km: MapKnowledge, n: int, seed: int, horizon: float) -> list[Sample]:
    """N execution scenarios of the belief `snap` (arguments checked)."""
    if not 1 <= n <= MAX_N:
        raise ValueError(f"--n must be in 1..{MAX_N}, not {n}")
    if seed < 0:
        raise ValueError(f"--seed must be >= 0, not {seed}")
    if not 0 < horizon <= MAX_HORIZON:
        raise ValueError(f"the horizon must be in (0, {MAX_HORIZON:.0f}] sim s, not {horizon}")
    belief = BeliefState.of(snap, km)
    return belief.scenarios(n, random.Random(seed))


def project_scenario(
    scenario: Any,
    km: MapKnowledge,
    n: int,
    seed: int,
    horizon: float = HORIZON,
    calibration: Calibration | None = None,
    keep: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[dict[str, Any], list[ExecutionScenario]]:
    """Project N execution scenarios in this process; returns the summary (`rhino project
    --json`) and, with `keep`, the scenarios themselves."""
    snap = start_snapshot(scenario, km)
    samples = draw_samples(snap, km, n, seed, horizon)
    kept: list[ExecutionScenario] = []
    t0 = time.perf_counter()
    records = project_samples(snap, km, samples, horizon, calibration, kept if keep else None, progress)
    return summarise(scenario.name, snap, records, seed, time.perf_counter() - t0), kept


def summarise(
    name: str, snap: CourierSnapshot, records: list[dict[str, Any]], seed: int, wall: float
) -> dict[str, Any]:
    """The summary of the outcomes of N projected scenarios from `snap` (see the module docstring)."""
    total = sum(r["weight"] for r in records) or 1.0
    requests = []
    for q in snap.requests:
        times = sorted(r["delivered"][q.id] for r in records if q.id in r["delivered"])
        p = sum(r["weight"] for r in records if q.id in r["delivered"]) / total
        requests.append(
            {
                "id": q.id,
                "item": q.item,
                "to": q.to,
                "p_delivered": round(p, 4),
                "delivered_at": _quantiles(times),
            }
        )
    flaws: dict[tuple[str, tuple[str, ...]], float] = {}
    orders: dict[tuple[str, ...], float] = {}
    for r in records:
        for kind, reqs in r["flaws"]:
            key = (kind, tuple(reqs))
            flaws[key] = flaws.get(key, 0.0) + r["weight"]
        orders[tuple(r["order"])] = orders.get(tuple(r["order"]), 0.0) + r["weight"]
    return {
        "scenario": name,
        "n": len(records),
        "seed": seed,
        "wall_time": round(wall, 3),
        "scenarios_per_s": round(len(records) / wall, 2) if wall > 0 else None,
        "events_per_scenario": round(sum(r["events"] for r in records) / max(len(records), 1), 1),
        "requests": requests,
        "flaws": [
            {"kind": kind, "probability": round(w / total, 4), "requests": list(reqs)}
            for (kind, reqs), w in sorted(flaws.items(), key=lambda kv: -kv[1])
        ],
        "outcomes": [
            {"order": list(order), "probability": round(w / total, 4)}
            for order, w in sorted(orders.items(), key=lambda kv: -kv[1])
        ],
    }


def _quantiles(times: list[float]) -> dict[str, float | None]:
    if not times:
        return {"mean": None, "p10": None, "p50": None, "p90": None}

    def q(p: float) -> float:
        k = min(len(times) - 1, max(0, round(p * (len(times) - 1))))
        return round(times[k], 1)

    return {"mean": round(statistics.fmean(times), 1), "p10": q(0.1), "p50": q(0.5), "p90": q(0.9)}
