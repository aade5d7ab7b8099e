"""Camera renderer throughput: frames per second at 240 x 320 on one core (target >= 100).

Run from the repository root: `python bench/camera.py [--frames N] [--grey]`.
The tour mixes hallway views (long walls, many doorways), office views with furniture, people
at their desks and letters on the desks, with random door angles, pan, tilt and lighting.
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from maps.satd import SatdMap  # noqa: E402
from world.camera import CameraRenderer, CameraView, ItemView, PersonView  # noqa: E402

TARGET_FPS = 100.0
SIZE = (240, 320)


def tour(satd: SatdMap, n: int, rng: np.random.Generator) -> list[CameraView]:
    """n camera views: a third in the hallway, the rest in rooms looking at furniture."""
    views = []
    furniture = list(satd.furniture.values())
    hw = satd.hallway
    for i in range(n):
        if i % 3 == 0:
            x = rng.uniform(hw.x0 + 0.5, hw.x1 - 0.5)
            y = rng.uniform(hw.y0 + 0.5, hw.y1 - 0.5)
            heading = rng.uniform(-math.pi, math.pi)
        else:
            f = furniture[rng.integers(len(furniture))]
            ax, ay, ath = f.approach_pose(rng.uniform(0.6, 3.0))
            x, y, heading = ax, ay, ath + rng.normal(0.0, 0.3)
        views.append(CameraView(x, y, heading, rng.normal(0.0, 0.2), rng.uniform(-0.5, 0.2)))
    return views


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=600)
    ap.add_argument("--grey", action="store_true", help="render grey images instead of colour")
    args = ap.parse_args()
    if hasattr(os, "sched_setaffinity"):
        os.sched_setaffinity(0, {sorted(os.sched_getaffinity(0))[0]})

    satd = SatdMap.load("a-wing")
    renderer = CameraRenderer(satd, seed=0)
    rng = np.random.default_rng(0)
    views = tour(satd, args.frames, rng)
    people = [
        PersonView(p.name, *satd.furniture[p.desk].approach_pose(-0.1)[:2]) for p in satd.people.values()
    ]
    items = [
        ItemView(f"letter-{i}", "letter", c, *satd.furniture[d].pose[:2], satd.furniture[d].size[2])
        for i, (c, d) in enumerate(
            zip(("red", "yellow", "green", "blue"), ("hanno-desk", "jan-desk", "oleg-desk", "wolfram-desk"))
        )
    ]
    doors = [{n: float(rng.uniform(0.0, math.pi / 2)) for n in satd.doors} for _ in range(8)]

    for v in views[:20]:  # warm-up: per-size tables, caches
        renderer.render(v, doors[0], items, people, size=SIZE, colour=not args.grey)
    t0 = time.perf_counter()
    for i, v in enumerate(views):
        renderer.render(v, doors[i % len(doors)], items, people, size=SIZE, colour=not args.grey)
    dt = time.perf_counter() - t0
    fps = len(views) / dt
    verdict = "PASS" if fps >= TARGET_FPS else "MISS"
    mode = "grey" if args.grey else "colour"
    print(
        f"camera render {SIZE[0]}x{SIZE[1]} {mode}: {fps:.0f} frames/s over {len(views)} frames "
        f"({1000 * dt / len(views):.2f} ms/frame; target {TARGET_FPS:.0f}) {verdict}"
    )
    return 0 if verdict == "PASS" else 1


if __name__ == "__main__":
    sys.exit(main())
