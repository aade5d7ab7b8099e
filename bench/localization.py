"""Localization benchmark: the running system (every module its own process) against ground truth.

1. Tour: `rhino up --scenario` (robot in A-117) at `--speed 10`, colli drives to desks in several
   rooms and back to the parking place; every pose estimate is compared with the ground truth of
   the same sim instant. Targets (the book reports 5–10 cm): mean <= 5 cm, p95 <= 12 cm, mean
   heading error <= 2 deg.
2. Global localization from a uniform start (`srv/global`), robot standing: in an office and at
   the symmetric middle of the hallway. Reports whether and when it converged (ambiguity 1,
   error < 0.2 m) or stayed ambiguous — and whether it ever claimed a wrong pose.
3. Kidnap: the scenario event {at: 30, kidnap: {rotate: 70}} while driving down the hallway;
   detection (the estimate stops being `localized`, or jumps by > 30 deg) within 10 s sim, and
   recovery.

    .venv/bin/python bench/localization.py [--speed 10] [--tour michael-desk,oleg-desk,...]
"""

from __future__ import annotations

import argparse
import math
import time

from navsystem import System, angle_diff, deg, match, percentile, truth_pose

from tcx import keys

TOUR = ["michael-desk", "oleg-desk", "hanno-desk", "wolfram-desk", "jan-desk", "nobody-desk", "parking"]


def tour(speed: float, places: list[str], global_trials: bool = True) -> None:
    from maps.satd import SatdMap

    satd = SatdMap.load()
    sys_ = System("name: loc-tour\nrobot:\n  pose: [24.0, 6.0, 90]\n", speed, "loc-tour")
    try:
        w0 = time.monotonic()
        for name in places:
            res, sim_s, wall_s = sys_.goto_place(list(satd.resolve_pose(name)))
            print(
                f"  goto {name:14s} {res.status if res else 'timeout':9s} {res.reason if res else '':12s} "
                f"{sim_s:6.1f} sim s {wall_s:5.1f} wall s"
            )
        wall = time.monotonic() - w0
        pairs = match(sys_.poses, sys_.truth)
        errs = [math.hypot(p.x - t[0], p.y - t[1]) for tr, p in pairs for t in [truth_pose(tr)]]
        herrs = [deg(angle_diff(p.theta, truth_pose(tr)[2])) for tr, p in pairs]
        moving = [e for (tr, _p), e in zip(pairs, errs) if abs(tr["velocity"][0]) > 0.05]
        loc = [p.localized for _tr, p in pairs]
        dist = sys_.last_truth().get("distance", 0.0)
        print(
            f"tour: {len(places)} gotos, {dist:.0f} m driven in {wall:.0f} wall s; "
            f"{len(pairs)} estimates matched with truth"
        )
        print(
            f"position error: mean {100 * sum(errs) / len(errs):.1f} cm (target <= 5), "
            f"p95 {100 * percentile(errs, 95):.1f} cm (target <= 12), max {100 * max(errs):.1f} cm; "
            f"while moving: mean {100 * sum(moving) / max(len(moving), 1):.1f} cm"
        )
        print(
            f"heading error: mean {sum(herrs) / len(herrs):.2f} deg (target <= 2), "
            f"p95 {percentile(herrs, 95):.2f} deg, "
            f"max {max(herrs):.2f} deg; localized {100 * sum(loc) / len(loc):.1f}% of the time"
        )
        verdict = (
            sum(errs) / len(errs) <= 0.05,
            percentile(errs, 95) <= 0.12,
            sum(herrs) / len(herrs) <= 2.0,
        )
        print("tour targets: " + ("PASS" if all(verdict) else "MISS " + str(verdict)))
        st = sys_.status.get("localization")
        if st:
            print(f"localization status: {st.info}")
        print(f"lag: {sys_.lag_report()}")

        for label, place in (
            (("office A-120 (at Michael's desk)", "michael-desk"), ("hallway middle (x = 14.7)", None))
            if global_trials
            else ()
        ):
            if place is not None:
                goal = list(satd.resolve_pose(place))
            else:
                goal = [14.7, 10.6, 0.0]
            sys_.goto_place(goal)
            global_trial(sys_, label)
            sys_.call(
                keys.srv("localization", "set_pose"),
                dict(zip(("x", "y", "theta"), truth_pose(sys_.last_truth()))),
            )
            sys_.wait_sim(2.0)
    finally:
        sys_.down()


def global_trial(sys_: System, label: str, duration: float = 30.0) -> None:
    """Uniform belief, robot standing for `duration` sim s; then, if not converged, active localization."""
    sys_.call(keys.srv("localization", "global"), {})
    t0 = sys_.sim_time()  # estimates after the uniform belief was set
    sys_.wait_sim(duration)
    conv, wrong, last, amb = _convergence(sys_, t0)
    if conv is not None:
        verdict = f"converged (ambiguity 1, error < 0.2 m) after {conv:.1f} sim s standing"
    else:
        verdict = f"stayed ambiguous standing for {duration:.0f} sim s (ambiguity values {amb})"
    claim = (
        f"claimed a wrong pose at {wrong[0]:.1f} s ({wrong[1]:.2f} m off)"
        if wrong
        else "never claimed a wrong pose"
    )
    print(
        f"global localization, {label}: {verdict}; {claim}; accuracy "
        f"{last.accuracy if last else float('nan'):.2f} m, {last.n_particles if last else 0} particles"
    )
    if conv is not None:
        return
    import threading

    from tcx.actions import ActionClient

    loc = ActionClient(sys_.bus, "active_localization", "localize")
    time.sleep(0.3)
    done = threading.Event()
    out: list = []
    feedback: list = []
    t1 = sys_.sim_time()
    loc.send_goal({"max_steps": 8}, lambda r: (out.append(r), done.set()), lambda f: feedback.append(f.data))
    done.wait(240)
    res = out[0] if out else None
    sys_.wait_sim(1.0)
    est, tr = sys_.last_pose(), sys_.last_truth()
    x, y, th = truth_pose(tr)
    err, herr = math.hypot(est.x - x, est.y - y), deg(angle_diff(est.theta, th))
    moves = [f["move"] for f in feedback if f.get("move")]
    print(
        f"  then active localization: {res.status + ' ' + res.reason if res else 'no result'} after "
        f"{sys_.sim_time() - t1:.1f} sim s, {len(moves)} moves; estimate {100 * err:.1f} cm "
        f"/ {herr:.1f} deg off, ambiguity {est.ambiguity}, localized {est.localized}"
    )


def _convergence(sys_: System, t0: float):
    with sys_.lock:
        poses = [p for p in sys_.poses if p.t > t0]
        truth = [tr for tr in sys_.truth if tr["t"] > t0]
    pairs = match(poses, truth)
    converged = wrong = None
    for tr, p in pairs:
        x, y, th = truth_pose(tr)
        err = math.hypot(p.x - x, p.y - y)
        if p.localized and err >= 0.2 and wrong is None:
            wrong = (p.t - t0, err)
        if p.ambiguity == 1 and p.accuracy < 0.5 and err < 0.2 and converged is None:
            converged = p.t - t0
    last = pairs[-1][1] if pairs else None
    return converged, wrong, last, sorted({p.ambiguity for _tr, p in pairs})


def kidnap(speed: float) -> None:
    yaml = (
        "name: loc-kidnap\nrobot:\n  pose: [27.0, 10.6, 180]\nevents:\n  - {at: 30, kidnap: {rotate: 70}}\n"
    )
    sys_ = System(yaml, speed, "loc-kidnap")
    try:
        if sys_.t_up > 25.0:
            print(
                f"  (the system came up at sim t={sys_.t_up:.1f}: "
                "the kidnap at t=30 comes before the robot is under way)"
            )
        done: list = []
        sys_.goto.send_goal({"goal": [3.0, 10.6, 180.0 * math.pi / 180]}, lambda r: done.append(r))
        t_end = time.monotonic() + 120
        while not any(e.kind == "kidnap" for e in sys_.events) and time.monotonic() < t_end:
            time.sleep(0.05)
        tk = next(e.t for e in sys_.events if e.kind == "kidnap")
        sys_.wait_sim(25.0)
        with sys_.lock:
            before = [p for p in sys_.poses if p.t < tk][-1]
            after = [p for p in sys_.poses if p.t >= tk]
        pairs = match(after, sys_.truth)
        detected = recovered = None
        for p in after:
            jump = deg(angle_diff(p.theta, before.theta)) > 30.0
            if detected is None and (not p.localized or p.ambiguity > 1 or jump):
                detected = p.t - tk
        for tr, p in pairs:
            x, y, th = truth_pose(tr)
            if p.localized and math.hypot(p.x - x, p.y - y) < 0.2 and deg(angle_diff(p.theta, th)) < 5.0:
                if recovered is None and (detected is not None and p.t - tk >= detected):
                    recovered = p.t - tk
            elif p.t - tk > (recovered or 1e9):
                recovered = None
        res = done[0] if done else None
        print(
            f"kidnap by 70 deg at t={tk:.1f}: "
            f"detected after {f'{detected:.1f}' if detected is not None else 'never'} sim s "
            f"(target <= 10: {'PASS' if detected is not None and detected <= 10 else 'MISS'}); "
            "estimate back within 0.2 m / 5 deg after "
            f"{f'{recovered:.1f}' if recovered is not None else 'never (in 25 s)'} sim s; "
            f"the goto meanwhile: {res.status + ' ' + res.reason if res else 'still running'}"
        )
        if res is None:
            sys_.goto.cancel(next(iter(sys_.goto.goals), ""))
        print(f"lag: {sys_.lag_report()}")
    finally:
        sys_.down()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--speed", type=float, default=10.0)
    ap.add_argument("--tour", default=",".join(TOUR))
    ap.add_argument("--skip-tour", action="store_true")
    ap.add_argument("--skip-kidnap", action="store_true")
    ap.add_argument("--skip-global", action="store_true")
    args = ap.parse_args()
    print(f"localization benchmark at --speed {args.speed:g}")
    if not args.skip_tour:
        tour(args.speed, args.tour.split(","), not args.skip_global)
    if not args.skip_kidnap:
        kidnap(args.speed)


if __name__ == "__main__":
    main()
