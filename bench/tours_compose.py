"""Tour composition benchmark (book §6.2.2): time to compose the rest of a tour in the museum.

Run: .venv/bin/python bench/tours_compose.py
Composes tours on maps/museum.yaml (23 exhibits, 77 pairs) with the distance prior and with a
learned SQLite table (a temporary one, filled with noisy examples for every pair), from the
central area and from exhibits in the middle of a tour; prints the median wall time of each over
repeats (target <= 50 ms), the prefixes expanded, whether the search was exact (below its node
bound), and the fit of the composed tour, with PASS/MISS.
"""

from __future__ import annotations

import random
import statistics
import tempfile
import time
from pathlib import Path

from maps.satd import SatdMap
from src_agent.tours.compose import compose_tour
from src_agent.tours.travel_times import PriorTimes, TravelModel, TravelTimes, positions_of

TARGET_MS = 50.0
REPEATS = 7
# (at, visited, time left): the start of a six-minute tour, one and two exhibits in, a longer tour
CASES = [
    ("central-area", (), 360.0),
    ("steam-turbine", ("steam-turbine",), 290.0),
    ("edison-dynamo", ("voltaic-pile", "edison-dynamo"), 200.0),
    ("central-area", (), 600.0),
]


def learned(satd: SatdMap, path: Path) -> TravelTimes:
    """A table with 1,016 examples (the book's number) spread over every pair, prior x crowd noise."""
    times = TravelTimes.for_map(satd, path)
    prior = PriorTimes(positions_of(satd))
    rng = random.Random(0)
    routes = sorted(tuple(sorted(p)) for p in satd.tour_pairs)  # a fixed order: sets follow the hash seed
    routes += [(name, "central-area") for name in satd.exhibits]
    for k in range(1016):
        a, b = routes[k % len(routes)]
        if rng.random() < 0.5:
            a, b = b, a
        times.record(a, b, prior.estimate(a, b).mean * rng.uniform(0.6, 2.5), at=float(k))
    return times


def bench(label: str, satd: SatdMap, times: TravelModel) -> bool:
    ok = True
    for at, visited, left in CASES:
        wall = []
        for _ in range(REPEATS):
            t0 = time.perf_counter()
            tour = compose_tour(at, set(visited), left, satd.exhibits, satd.tour_pairs, times)
            wall.append((time.perf_counter() - t0) * 1000)
        ms = statistics.median(wall)
        ok &= ms <= TARGET_MS
        verdict = "PASS" if ms <= TARGET_MS else "MISS"
        bound = "" if tour.exact else " (node bound)"
        print(
            f"{label:8s} from {at:14s} {left:5.0f} s left: {ms:6.1f} ms  {verdict}  {tour.nodes:6d} prefixes"
            f"{bound}  {len(tour.exhibits)} exhibits, predicted {tour.predicted_s:.0f} s"
        )
    return ok


def main() -> None:
    satd = SatdMap.load("museum")
    print(
        f"museum: {len(satd.exhibits)} exhibits, {len(satd.tour_pairs)} pairs; target <= {TARGET_MS:.0f} ms"
    )
    ok = bench("prior", satd, PriorTimes(positions_of(satd)))
    with tempfile.TemporaryDirectory() as tmp:
        with learned(satd, Path(tmp) / "travel-times.sqlite") as times:
            ok &= bench("learned", satd, times)
    print("PASS" if ok else "MISS")


if __name__ == "__main__":
    main()
