"""Navigation benchmark: random room-to-room tasks between desk approach poses, end to end.

`rhino up --scenario` (every module its own process), all doors open, the robot in A-117; colli
drives to one desk after another (random order, never the same desk twice in a row). Reports
the success rate (target >= 98 %), collisions from ground truth (target 0 with walls and doors;
other kinds are listed), the mean speed in the hallway while driving (target >= 0.7 m/s; away from
the doorways, where colli drives in hallway mode — the figure over the whole hallway, doorway
approaches at doorway speed included, is printed too), the
mean duration of a task, how far from the desk's pose the robot came to rest (position and
heading, ground truth; colli's tolerances are 15 cm and 10 deg), the failures with their
reasons, and the modules' lag.

    .venv/bin/python bench/nav.py [--tasks 50] [--speed 10] [--seed 3]
"""

from __future__ import annotations

import argparse
import math
import random
import time
from collections import Counter

from navsystem import System, angle_diff

from tcx.bus import Unavailable

DOORWAY_ZONE = 0.8  # m: colli's doorway mode (0.3 m/s) starts this close to a doorway's centre
DESKS = [
    "michael-desk",
    "dieter-desk",
    "meeting-table",
    "wolfram-desk",
    "librarian-desk",
    "hanno-desk",
    "jan-desk",
    "nobody-desk",
    "oleg-desk",
]


def _off(pose: list[float] | None, goal: tuple[float, float, float]) -> tuple[float, float]:
    """Distance (m) and heading difference (deg) of a ground-truth pose [x, y, deg] from a goal pose."""
    if not pose:
        return math.nan, math.nan
    x, y, h = pose
    return math.hypot(x - goal[0], y - goal[1]), math.degrees(angle_diff(math.radians(h), goal[2]))


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--tasks", type=int, default=50)
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=3)
    ap.add_argument(
        "--timeout", type=float, default=120.0, help="wall seconds per task before it counts as failed"
    )
    args = ap.parse_args()
    from maps.satd import SatdMap

    satd = SatdMap.load()
    rng = random.Random(args.seed)
    print(
        f"navigation benchmark: {args.tasks} random desk-to-desk "
        f"tasks at --speed {args.speed:g}, seed {args.seed}"
    )
    start = "[24.0, 6.0, 90]"
    sys_ = System(f"name: nav\nrobot:\n  pose: {start}\n", args.speed, "nav")
    restarts = 0
    events: list = []
    truth: list = []
    try:
        here = None
        results = []
        w0 = time.monotonic()
        i = 0
        dest = None
        while i < args.tasks:
            if dest is None:
                dest = rng.choice([d for d in DESKS if d != here])
            try:
                before = sys_.last_truth().get("collisions", 0)
                goal = satd.resolve_pose(dest)
                res, sim_s, wall_s = sys_.goto_place(list(goal), timeout=args.timeout)
            except (
                Unavailable
            ) as exc:  # the system itself went away (killed from outside): start it again here
                restarts += 1
                tr = sys_.last_truth()
                print(f"  the system stopped answering ({exc}); starting it again at the robot's last pose")
                events += list(sys_.events)
                truth += list(sys_.truth)
                sys_.down()
                x, y, h = tr.get("pose", [24.0, 6.0, 90.0])
                sys_ = System(
                    f"name: nav\nrobot:\n  pose: [{x:.3f}, {y:.3f}, {h:.1f}]\n", args.speed, "nav", fresh=True
                )
                continue
            tr = sys_.last_truth()
            status_ = res.status if res else "timeout"
            reason = (res.reason if res else "no result") or ""
            off = _off(tr.get("pose"), goal)
            results.append(
                (
                    dest,
                    status_,
                    reason,
                    sim_s,
                    tr.get("collisions", 0) - before,
                    res.data if res else None,
                    off,
                )
            )
            print(
                f"  {i + 1:3d} {here or 'A-117':15s} -> "
                f"{dest:15s} {status_:9s} {reason:18s} {sim_s:6.1f} sim s"
                f"   at rest {off[0] * 100:5.1f} cm {off[1]:5.1f} deg off",
                flush=True,
            )
            if res is None:
                sys_.call("rhino/colli/srv/stop", {})
            here, dest = dest, None
            i += 1
        wall = time.monotonic() - w0
        ok = [r for r in results if r[1] == "succeeded"]
        rate = len(ok) / len(results)
        print(
            f"success: {len(ok)}/{len(results)} = {100 * rate:.1f}% (target >= 98%: "
            f"{'PASS' if rate >= 0.98 else 'MISS'})"
            + (
                f"; the system was killed from outside and started again {restarts} time(s)"
                if restarts
                else ""
            )
        )
        with sys_.lock:
            events += list(sys_.events)
            truth += list(sys_.truth)
        cols = [e.data for e in events if e.kind == "collision"]
        kinds = Counter(c.get("obstacle") for c in cols)
        hard = kinds.get("wall", 0) + kinds.get("door", 0)
        print(
            f"collisions (ground truth): {len(cols)} in all, {hard} with walls and doors (target 0: "
            f"{'PASS' if hard == 0 else 'MISS'}); by kind {dict(kinds)}; "
            f"objects {sorted({c.get('object') for c in cols})}"
        )

        def doorway_dist(tr: dict) -> float:
            return min(
                math.hypot(tr["pose"][0] - d.centre[0], tr["pose"][1] - d.centre[1])
                for d in satd.doors.values()
            )

        hall = [tr for tr in truth if tr.get("room") == "hallway" and abs(tr["velocity"][0]) > 0.05]
        speeds = [abs(tr["velocity"][0]) for tr in hall]
        proper = [abs(tr["velocity"][0]) for tr in hall if doorway_dist(tr) > DOORWAY_ZONE]
        mean_all = sum(speeds) / max(len(speeds), 1)
        mean_v = sum(proper) / max(len(proper), 1)
        print(
            f"mean speed in the hallway while driving: {mean_v:.2f} m/s away from doorways (> "
            f"{DOORWAY_ZONE} m from a doorway's centre, where colli is in hallway mode; target >= 0.7: "
            f"{'PASS' if mean_v >= 0.7 else 'MISS'}; {len(proper)} samples); {mean_all:.2f} m/s over "
            f"the whole hallway including the doorway approaches at doorway speed ({len(speeds)} samples)"
        )
        if ok:
            print(
                f"mean task duration: {sum(r[3] for r in ok) / len(ok):.1f} sim s (succeeded tasks); "
                f"{sum(1 for _ in ok)} tasks, {wall:.0f} wall s"
            )
            dist, head = sorted(r[6][0] for r in ok), sorted(r[6][1] for r in ok)
            print(
                f"at rest (ground truth, succeeded tasks): {100 * sum(dist) / len(dist):.1f} cm mean, "
                f"{100 * dist[-1]:.1f} cm max from the desk's position; heading {sum(head) / len(head):.1f} "
                f"deg mean, {head[-1]:.1f} deg max (colli's tolerances: 15 cm, 10 deg)"
            )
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
