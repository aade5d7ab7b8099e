"""Planner benchmark: time to a full navigation function on the A-wing grid, and agreement with Dijkstra.

Run: .venv/bin/python bench/planner.py
Prints the grid, the time per navigation function (median over destinations and repeats; target
<= 100 ms), the time to rebuild the grid after a door belief changes, and the max/mean relative
difference from `scipy.sparse.csgraph.dijkstra` on the same graph, each with PASS/MISS.
"""

from __future__ import annotations

import math
import os
import statistics
import time

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import dijkstra

from maps.satd import SatdMap
from modules.planner.navfn import BLOCK_COST, Planner

TARGET_MS = 100.0
TOLERANCE = 1e-6
DESTINATIONS = ("michael-desk", "wolfram-shelf", "parking", "hallway-west", "nobody-desk", "librarian-desk")


def oracle(cost: np.ndarray, resolution: float, sources: np.ndarray) -> np.ndarray:
    ny, nx = cost.shape
    free = cost < BLOCK_COST
    idx = np.arange(ny * nx).reshape(ny, nx)
    rows, cols, weights = [], [], []
    for dr, dc in ((0, 1), (1, 0), (1, 1), (1, -1)):
        a = idx[0 : ny - dr, max(0, -dc) : nx - max(0, dc)].ravel()
        b = idx[dr:ny, max(0, dc) : nx - max(0, -dc) or None].ravel()
        ok = free.ravel()[a] & free.ravel()[b]
        a, b = a[ok], b[ok]
        w = math.hypot(dr, dc) * resolution * 0.5 * (cost.ravel()[a] + cost.ravel()[b])
        rows += [a, b]
        cols += [b, a]
        weights += [w, w]
    graph = coo_matrix(
        (np.concatenate(weights), (np.concatenate(rows), np.concatenate(cols))), shape=(ny * nx, ny * nx)
    )
    return dijkstra(graph.tocsr(), indices=sources, min_only=True).reshape(ny, nx)


def main() -> None:
    satd = SatdMap.load("a-wing")
    planner = Planner(satd)
    g = planner.grid
    print(
        f"grid: {g.shape[1]} x {g.shape[0]} cells at {g.resolution} m ({int(g.free.sum())} free "
        f"after inflating by {planner.params.robot_radius} m), 8-connected"
    )
    planner.navfn(satd.resolve_pose(DESTINATIONS[0])[:2])  # warm-up
    times, cpu, iterations, max_rel, mean_rel = [], [], [], 0.0, []
    for name in DESTINATIONS:
        goal = satd.resolve_pose(name)[:2]
        for _ in range(3):
            t0, c0 = time.perf_counter(), time.process_time()
            nf = planner.navfn(goal)
            times.append((time.perf_counter() - t0) * 1000.0)
            cpu.append((time.process_time() - c0) * 1000.0)
        iterations.append(nf.iterations)
        assert nf.converged, f"value iteration did not converge for {name}"
        ref = oracle(g.cost, g.resolution, np.flatnonzero(np.isfinite(nf.seeds.ravel())))
        same = np.array_equal(np.isfinite(ref), np.isfinite(nf.values))
        fin = np.isfinite(ref)
        rel = np.abs(nf.values[fin] - ref[fin]) / np.maximum(ref[fin], 1e-9)
        max_rel = max(max_rel, float(rel.max()) if same else math.inf)
        mean_rel.append(float(rel.mean()))
    median = statistics.median(cpu)
    t0 = time.perf_counter()
    planner.set_door_beliefs({"A-120": 0.0})
    rebuild = (time.perf_counter() - t0) * 1000.0
    # CPU time is the figure judged: on a shared machine wall time measures the other processes too.
    print(
        f"navigation function: median {median:.1f} ms CPU (wall: median {statistics.median(times):.1f}, "
        f"max {max(times):.1f} ms; load average {os.getloadavg()[0]:.1f}) over {len(times)} runs "
        f"({min(iterations)}-{max(iterations)} iterations of 8 line sweeps)  target <= {TARGET_MS:.0f} ms  "
        f"{'PASS' if median <= TARGET_MS else 'MISS'}"
    )
    print(f"grid rebuild after a door belief change: {rebuild:.1f} ms")
    print(
        f"agreement with scipy dijkstra: max relative difference {max_rel:.2e}, "
        f"mean {statistics.mean(mean_rel):.2e}  "
        f"tolerance {TOLERANCE:.0e}  {'PASS' if max_rel <= TOLERANCE else 'MISS'}"
    )


if __name__ == "__main__":
    main()
