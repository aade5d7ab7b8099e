"""Navigation benchmark: random room-to-room tasks between desk approach poses, end to end.

`rhino up --scenario` (every module its own process), all doors open, the robot in A-117; colli
drives to one desk after another (random order, never the same desk twice in a row). Reports
the success rate (target >= 98 %), collisions from ground truth (target 0 with walls and doors;
other kinds are listed), the mean speed in the hallway while driving (target >= 0.7 m/s), the
mean duration of a task, the failures with their reasons, and the modules' lag.

    .venv/bin/python bench/nav.py [--tasks 50] [--speed 10] [--seed 3]
"""

from __future__ import annotations

import argparse
import random
import time
from collections import Counter

from navsystem import System

DESKS = ["michael-desk", "dieter-desk", "meeting-table", "wolfram-desk", "librarian-desk", "hanno-desk", "jan-desk",
         "nobody-desk", "oleg-desk"]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=120.0, help="wall seconds per task before it counts as failed")
    args = ap.parse_args()
    from maps.satd import SatdMap

    satd = SatdMap.load()
    rng = random.Random(args.seed)
    print(f"navigation benchmark: {args.tasks} random desk-to-desk tasks at --speed {args.speed:g}, seed {args.seed}")
    sys_ = System("name: nav\nrobot:\n  pose: [24.0, 6.0, 90]\n", args.speed, "nav")
    try:
        here = None
        results = []
        w0 = time.monotonic()
        for i in range(args.tasks):
            dest = rng.choice([d for d in DESKS if d != here])
            before = sys_.last_truth().get("collisions", 0)
            res, sim_s, wall_s = sys_.goto_place(list(satd.resolve_pose(dest)), timeout=args.timeout)
            tr = sys_.last_truth()
            status = res.status if res else "timeout"
            reason = (res.reason if res else "no result") or ""
            results.append((dest, status, reason, sim_s, tr.get("collisions", 0) - before, res.data if res else None))
            print(f"  {i + 1:3d} {here or 'A-117':15s} -> {dest:15s} {status:9s} {reason:18s} {sim_s:6.1f} sim s")
            if res is None:
                sys_.call("rhino/colli/srv/stop", {})
            here = dest
        wall = time.monotonic() - w0
        ok = [r for r in results if r[1] == "succeeded"]
        rate = len(ok) / len(results)
        print(f"success: {len(ok)}/{len(results)} = {100 * rate:.1f}% (target >= 98%: {'PASS' if rate >= 0.98 else 'MISS'})")
        with sys_.lock:
            cols = [e.data for e in sys_.events if e.kind == "collision"]
            truth = list(sys_.truth)
        kinds = Counter(c.get("obstacle") for c in cols)
        hard = kinds.get("wall", 0) + kinds.get("door", 0)
        print(f"collisions (ground truth): {len(cols)} in all, {hard} with walls and doors (target 0: "
              f"{'PASS' if hard == 0 else 'MISS'}); by kind {dict(kinds)}; objects {sorted({c.get('object') for c in cols})}")
        hall = [abs(tr["velocity"][0]) for tr in truth if tr.get("room") == "hallway" and abs(tr["velocity"][0]) > 0.05]
        mean_v = sum(hall) / max(len(hall), 1)
        print(f"mean speed in the hallway while driving: {mean_v:.2f} m/s (target >= 0.7: {'PASS' if mean_v >= 0.7 else 'MISS'}); "
              f"{len(hall)} samples")
        if ok:
            print(f"mean task duration: {sum(r[3] for r in ok) / len(ok):.1f} sim s (succeeded tasks); "
                  f"{truth[-1]['distance'] if truth else 0:.0f} m driven in {wall:.0f} wall s")
        for r in results:
            if r[1] != "succeeded":
                print(f"  FAILED -> {r[0]}: {r[1]} {r[2]} {r[5] or ''}")
        for name in ("localization", "colli", "door_estimator", "planner"):
            st = sys_.status.get(name)
            if st:
                print(f"  {name}: {st.info}")
        print(f"lag: {sys_.lag_report()}")
    finally:
        sys_.down()


if __name__ == "__main__":
    main()
