"""Benchmarks of the RPL runtime (src_agent.rpl). Run: .venv/bin/python bench/rpl.py

Prints each figure with its target and PASS/MISS. A benchmark, not a test: CI does not fail on it.

1. Scheduler events per second on the virtual clock: many tasks running ``loop(wait_time(d))``
   (projection workload). An event is one dispatch of a thread by the scheduler (a timer or a
   fluent change resuming a waiting task). Target >= 300 000 / s on one core.
2. Latency from a fluent update posted by another thread to the wake-up of the task waiting for
   it, on the realtime clock (the bus-binding path). Target p99 <= 1 ms.
3. Cost of swap_plan on a running plan: replace a running inline subplan (evaporate its task
   subtree, start the new subplan, rewrite the ancestors' nodes). Target <= 200 us.
"""

from __future__ import annotations

import argparse
import gc
import statistics
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from src_agent.rpl import (
    Interpreter,
    RealtimeClock,
    VirtualClock,
    loop,
    named,
    par,
    prim,
    ref,
    seq,
    set_fluent,
    wait_for,
    wait_time,
)


def report(label: str, value: float, unit: str, target: str, ok: bool | None) -> None:
    verdict = "" if ok is None else ("PASS" if ok else "MISS")
    number = f"{value:>12,.3f}" if value < 100 else f"{value:>12,.0f}"
    print(f"{label:<66} {number} {unit:<5} target {target:<10} {verdict}")


def bench_events(n_tasks: int, sim_seconds: float) -> tuple[float, int, float]:
    ip = Interpreter(VirtualClock())
    durations = [0.5 + (i % 11) * 0.1 for i in range(n_tasks)]
    ip.spawn(par(*[loop(wait_time(d)) for d in durations]))
    gc.collect()
    t0 = time.perf_counter()
    ip.run_until(sim_seconds)
    wall = time.perf_counter() - t0
    return ip.dispatches / wall, ip.dispatches, wall


def bench_mixed(n_tasks: int, sim_seconds: float) -> float:
    """Loops whose bodies are sequences with fluent updates and waits on fluent networks."""
    ip = Interpreter(VirtualClock())
    for i in range(n_tasks):
        ip.fluent(f"F{i}", 0)
    ip.fluent("T", 0)
    ip.register_primitive("TICK", lambda ctx: ctx.fluent("T").set(ctx.fluent("T").value + 1))
    ip.spawn(
        par(
            loop(seq(wait_time(0.25), prim("TICK"))),
            *[
                loop(
                    seq(
                        wait_time(0.5 + (i % 5) * 0.1),
                        set_fluent(f"F{i}", ref("T")),
                        wait_for(ref(f"F{i}") >= 0),
                    )
                )
                for i in range(n_tasks)
            ],
        )
    )
    gc.collect()
    t0 = time.perf_counter()
    ip.run_until(sim_seconds)
    return ip.dispatches / (time.perf_counter() - t0)


def bench_latency(samples: int) -> list[float]:
    ip = Interpreter(RealtimeClock())
    ip.fluent("PING", False)
    woke: list[float] = []
    ready = threading.Event()

    def mark(ctx) -> None:
        woke.append(time.perf_counter())
        ready.set()

    ip.register_primitive("MARK", mark)
    ip.spawn(loop(seq(wait_for(ref("PING")), prim("MARK"), set_fluent("PING", False))))
    runner = threading.Thread(target=ip.run_forever, daemon=True)
    runner.start()
    time.sleep(0.05)
    latencies = []
    for i in range(samples):
        ready.clear()
        t0 = time.perf_counter()
        ip.set_fluent_threadsafe("PING", True)
        if not ready.wait(1.0):
            raise RuntimeError("the waiting task never woke up")
        latencies.append(woke[-1] - t0)
        time.sleep(0.0002 + (i % 7) * 0.0001)  # let the interpreter go idle on its condition
    ip.stop()
    runner.join(2.0)
    return latencies


def bench_swap(n_swaps: int) -> float:
    ip = Interpreter(VirtualClock())
    background = [named(f"S{i}", loop(wait_time(1.0))) for i in range(20)]
    bodies = [seq(wait_time(10), prim("NOP")), seq(wait_time(20), prim("NOP"), prim("NOP"))]
    ip.register_primitive("NOP", lambda ctx: None)
    top = ip.spawn(
        par(*background, named("CONTROL", seq(wait_time(1), named("NAV-STEP", bodies[0]), prim("NOP"))))
    )
    ip.run_until(2.0)
    gc.collect()
    t0 = time.perf_counter()
    for i in range(n_swaps):
        ip.swap_named(top, "NAV-STEP", bodies[(i + 1) % 2])
    per_swap = (time.perf_counter() - t0) / n_swaps
    ip.run_until(3.0)
    nav = ip.find_task("NAV-STEP", top)
    assert nav is not None and not nav.done and nav.children[0].node == bodies[n_swaps % 2]
    return per_swap


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="smaller runs")
    args = parser.parse_args()
    scale = 0.2 if args.quick else 1.0

    print(f"RPL runtime benchmarks (python {sys.version.split()[0]})")
    rate, events, wall = bench_events(2000, 300.0 * scale)
    report(
        f"scheduler events/s, virtual clock (2000 loops, {events:,} events)",
        rate,
        "ev/s",
        ">= 300000",
        rate >= 300_000,
    )
    mixed = bench_mixed(500, 200.0 * scale)
    report("scheduler events/s, virtual clock (seq + fluent nets, 500 loops)", mixed, "ev/s", "-", None)
    latencies = sorted(bench_latency(int(2000 * scale)))
    p50 = statistics.median(latencies) * 1e3
    p99 = latencies[int(0.99 * (len(latencies) - 1))] * 1e3
    report(f"fluent set from another thread -> task wake, p50 (n={len(latencies)})", p50, "ms", "-", None)
    report("fluent set from another thread -> task wake, p99", p99, "ms", "<= 1 ms", p99 <= 1.0)
    report("  ... max", latencies[-1] * 1e3, "ms", "-", None)
    swap = bench_swap(int(2000 * scale)) * 1e6
    report("swap_plan of a running inline subplan (20 busy branches)", swap, "us", "<= 200 us", swap <= 200)


if __name__ == "__main__":
    main()
