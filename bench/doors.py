"""Door estimator benchmark: driving the hallway past every door, in random states.

`rhino up --scenario` with every door randomly open (90 deg) or closed, the robot at the east end
of the hallway; colli drives it to the west end and back; before the way back the doors are set
to new random states (a person moves them; the estimator has to notice). Five times a wall
second the benchmark asks the door estimator for its beliefs (`srv/register`) and compares each
door within 3 m of the robot (ground truth) with the true state and angle:

* classification: the state the estimator has published (`DoorState` on its keys: what clients
  see; before that the answer of `srv/register`; "unknown" counts as wrong) at every ground-truth
  sample (5 Hz sim), for every door within 3 m, against the truth (open > 60 deg, closed < 10 deg)
  — target >= 99 %;
* angle error of the believed angle (polled from `srv/register` as fast as it answers) — target
  <= 10 deg (mean; p95 printed too).

    .venv/bin/python bench/doors.py [--speed 10] [--seed 1] [--laps 1]
"""

from __future__ import annotations

import argparse
import math
import random
import threading
import time

from navsystem import System, percentile

from tcx import keys

OPEN, CLOSED = 90.0, 0.0
NEAR = 3.0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument(
        "--laps", type=int, default=2, help="east-west-east laps; doors re-randomised on every leg"
    )
    args = ap.parse_args()
    from maps.satd import SatdMap

    satd = SatdMap.load()
    rng = random.Random(args.seed)
    doors = {d: rng.choice(("open", "closed")) for d in sorted(satd.doors)}
    yaml = "name: doors\nrobot:\n  pose: [27.0, 10.6, 180]\ndoors:\n" + "".join(
        f"  {d}: {s}\n" for d, s in doors.items()
    )
    print(
        f"door benchmark at --speed {args.speed:g}, seed {args.seed}: "
        f"{sum(s == 'open' for s in doors.values())} of {len(doors)} doors open at the start"
    )
    sys_ = System(yaml, args.speed, "doors")
    samples: list[
        tuple[str, str, str, float, float, float]
    ] = []  # door, truth state, belief, truth deg, belief deg, dist
    stop = threading.Event()

    def poll() -> None:
        while not stop.is_set():
            try:
                reply = sys_.call(
                    keys.srv("door_estimator", "register"), {"client": "bench", "doors": "all"}, timeout=2.0
                )
            except Exception:  # a missed poll is no sample
                time.sleep(0.2)
                continue
            tr = sys_.last_truth()
            if reply.ok and tr:
                x, y = tr["pose"][0], tr["pose"][1]
                for name, b in reply.data["doors"].items():
                    cx, cy = satd.doors[name].centre
                    dist = math.hypot(x - cx, y - cy)
                    if dist <= NEAR:
                        deg = float(tr["doors"][name])
                        truth = "open" if deg > 60.0 else "closed" if deg < 10.0 else "ajar"
                        samples.append((name, truth, b["state"], deg, math.degrees(b["angle"]), dist))
            time.sleep(0.02)

    initial = sys_.call(keys.srv("door_estimator", "register"), {"client": "bench", "doors": "all"}).data[
        "doors"
    ]
    th = threading.Thread(target=poll, daemon=True)
    th.start()
    try:
        legs = []
        for _ in range(args.laps):
            legs += [[3.0, 10.6, math.pi], [27.0, 10.6, 0.0]]
        for i, goal in enumerate(legs):
            if i:
                doors = {d: rng.choice(("open", "closed")) for d in sorted(satd.doors)}
                for d, s in doors.items():
                    sys_.call(
                        keys.srv("world", "door"), {"room": d, "state": "open" if s == "open" else "close"}
                    )
                sys_.wait_sim(3.0)  # people move doors at a human pace (45 deg/s)
            res, sim_s, wall_s = sys_.goto_place(goal)
            print(
                f"  leg {i + 1}: goto ({goal[0]:.0f}, {goal[1]:.1f}) "
                f"{res.status if res else 'timeout'} {res.reason if res else ''} "
                f"in {sim_s:.0f} sim s; {sum(s == 'open' for s in doors.values())} doors open"
            )
    finally:
        stop.set()
        th.join(2.0)
    try:
        with sys_.lock:
            truth = list(sys_.truth)
            stream = {d: sorted(v, key=lambda m: m.t) for d, v in sys_.doors.items()}
        classified = []  # door, truth state, published state
        for tr in truth:
            x, y = tr["pose"][0], tr["pose"][1]
            for name, door in satd.doors.items():
                if math.hypot(x - door.centre[0], y - door.centre[1]) > NEAR:
                    continue
                deg = float(tr["doors"][name])
                state = "open" if deg > 60.0 else "closed" if deg < 10.0 else "ajar"
                if state == "ajar":
                    continue  # moving: a person is pushing it
                seen = [m for m in stream.get(name, []) if m.t <= tr["t"] + 1e-6]
                classified.append((name, state, seen[-1].state if seen else initial[name]["state"]))
        wrong = [c for c in classified if c[2] != c[1]]
        unknown = [c for c in wrong if c[2] == "unknown"]
        acc = 1.0 - len(wrong) / max(len(classified), 1)
        settled = [s for s in samples if s[1] in ("open", "closed")]
        right = [s for s in settled if s[2] == s[1]]
        print(
            f"classification within {NEAR:.0f} m: "
            f"{len(classified) - len(wrong)}/{len(classified)} = {100 * acc:.2f}% (target >= 99%: "
            f"{'PASS' if acc >= 0.99 else 'MISS'}); wrong: {len(wrong)} ({len(unknown)} not yet seen)"
        )
        by_door: dict[str, int] = {}
        for c in wrong:
            by_door[f"{c[0]} ({c[1]} seen as {c[2]})"] = by_door.get(f"{c[0]} ({c[1]} seen as {c[2]})", 0) + 1
        if by_door:
            print(f"  wrong samples by door: {dict(sorted(by_door.items()))}")
        print(f"polled beliefs within {NEAR:.0f} m: {len(right)}/{len(settled)} right")
        for state in ("open", "closed"):
            errs = [abs(s[4] - s[3]) for s in settled if s[1] == state and s[2] == state]
            if errs:
                print(
                    f"angle error, {state} doors: mean {sum(errs) / len(errs):.1f} deg, "
                    f"p95 {percentile(errs, 95):.1f} deg, max {max(errs):.1f} deg ({len(errs)} samples)"
                )
        errs = [abs(s[4] - s[3]) for s in right]
        if errs:
            mean = sum(errs) / len(errs)
            print(
                f"angle error, all: mean {mean:.1f} deg (target <= 10: {'PASS' if mean <= 10 else 'MISS'}), "
                f"p95 {percentile(errs, 95):.1f} deg"
            )
        st = sys_.status.get("door_estimator")
        if st:
            print(f"door_estimator status: {st.info}")
        print(f"lag: {sys_.lag_report()}")
    finally:
        sys_.down()


if __name__ == "__main__":
    main()
