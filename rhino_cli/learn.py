"""`rhino learn nav --from PLACE --to PLACE`: one XFRMLEARN session on the real system (book ch. 5).

The session brings up its own system (world and functional layer under supervisord, without the
SRC: the session is the one sending the robot), with the robot at the start place, and runs
`src_agent.learning.xfrmlearn.XfrmLearn` with a runner on the bus: a run drives the robot back
to the start if it is not there (default plan, not measured), then executes the task under the
plan being tested — its macro expansion (`LearnedNavigation.expansion`: path constraints as via
points, parameterizations by region) in colli's goto — while recording the behaviour trace
from the bus (the localization's estimate, odometry's speeds, colli's travel mode; never
ground truth). The learned plan goes into the plan library, the rules' success counts into
the data directory; both outlive the session and the next `rhino run` uses the plan.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from pathlib import Path
from typing import Any

from maps.satd import SatdMap
from rhino_cli import launch, paths
from rhino_cli.client import BusClient
from src_agent.knowledge import MapKnowledge
from src_agent.learning.navigation import LearnedNavigation
from src_agent.learning.rules import RuleStats
from src_agent.learning.skeleton import Skeleton
from src_agent.learning.srnp import PlanLibrary, PlanLibraryError, Srnp
from src_agent.learning.trace import BehaviourTrace, TraceSample
from src_agent.learning.xfrmlearn import Session, XfrmLearn
from tcx import keys, topics
from tcx.actions import ActionClient
from tcx.messages import ActionResult, Odometry, PoseEstimate

AT_START = 0.3  # m: the robot counts as at the start place
# The default plan: the MDP navigation with colli's one general-purpose parameterization
# everywhere (office mode: sonars on, 0.45 m/s) — the book's monolithic default plan "optimized
# for average performance" (§5.1). The courier's hand-written Fig. 3.9 policy, which switches
# modes by region, is itself an SRNP of the kind the session learns (§3.3.2).
DEFAULT_MODE = "office"
RUN_TIMEOUT = 240.0  # wall s a single goto may take
RETRIES = 3  # a measured goto that ended blocked or lost is sent again this often
# A session drives for hours of sim time: a full battery lasts ~60 runs of a 28 m task, and at
# level 0 the motors get no power. Below LOW the robot docks at the parking place until FULL.
BATTERY_LOW, BATTERY_FULL = 0.25, 0.9


class BusRunner:
    """Runs the navigation task on the system over the bus and records its behaviour trace."""

    def __init__(self, bus: Any, km: MapKnowledge, start: str, goal: str, speed: float) -> None:
        self.km, self.start, self.goal = km, km.place(start), goal
        self.bus = bus
        self.goto = ActionClient(bus, "colli", "goto")
        self.lock = threading.Lock()
        self.pose: PoseEstimate | None = None
        self.mode = ""
        self.samples: list[TraceSample] | None = None  # recording while a list
        self.timeout = RUN_TIMEOUT * max(1.0, 20.0 / speed)
        self.truth: dict[str, Any] = {}  # for the report of a failed run only, never for the trace
        self.battery = 1.0
        self.charged = threading.Event()
        bus.on(topics.BATTERY, self._on_battery, latest=True)
        bus.on(topics.POSE, self._on_pose, latest=True)
        bus.on(topics.ODOMETRY, self._on_odometry)
        bus.on(topics.WORLD_TRUTH, lambda msg, _k: setattr(self, "truth", msg.data), latest=True)

    def _on_pose(self, msg: PoseEstimate, _key: str) -> None:
        with self.lock:
            self.pose = msg

    def _on_odometry(self, msg: Odometry, _key: str) -> None:
        with self.lock:
            if self.samples is not None and self.pose is not None:
                p = self.pose
                self.samples.append(TraceSample(msg.t, p.x, p.y, p.theta, msg.v, msg.w, self.mode))

    def _on_battery(self, msg: Any, _key: str) -> None:
        self.battery = float(msg.level)
        if self.battery >= BATTERY_FULL:
            self.charged.set()

    def _recharge(self) -> bool:
        """Dock at the parking place and wait (sim time passes) until the battery is full again."""
        p = self.km.place("parking")
        _say(f"  battery at {self.battery:.0%}: docking at the parking place to charge")
        self.charged.clear()
        if not self._mode("auto"):
            return False
        res = self._drive({"goal": [p.x, p.y, p.theta]})
        if res is None or res.status != "succeeded":
            return False
        ok = self.charged.wait(self.timeout * 20)
        _say(f"  battery at {self.battery:.0%}: back to work" if ok else "  the battery did not charge")
        return ok

    def robot_xy(self) -> tuple[float, float] | None:
        with self.lock:
            return None if self.pose is None else (self.pose.x, self.pose.y)

    def _drive(self, args: dict[str, Any]) -> ActionResult | None:
        done = threading.Event()
        out: list[ActionResult] = []

        def feedback(fb: Any) -> None:
            self.mode = str(fb.data.get("mode", self.mode))

        for _ in range(2):  # `unavailable`: a fresh session's first goal may not reach colli
            self.goto.send_goal(args, lambda r: (out.append(r), done.set()), feedback)
            if not done.wait(self.timeout):
                return None
            if out[-1].reason != "unavailable":
                break
            done.clear()
        return out[-1]

    def _failed(self, label: str, res: ActionResult | None) -> None:
        """What the next person needs to find out why: colli's last word, the estimate, the truth."""
        xy, tr = self.robot_xy(), self.truth
        _say(
            f"  {label}: goto {'timed out' if res is None else f'{res.status} ({res.reason})'}; estimate "
            f"{tuple(round(c, 2) for c in xy) if xy else None}, truth {tr.get('pose')}, "
            f"collisions {tr.get('collisions')}, doors {tr.get('doors')}"
        )

    def _mode(self, mode: str) -> bool:
        reply = self.bus.call(keys.srv("colli", "set_travel_mode"), {"mode": mode}, timeout=5.0)
        return bool(reply.ok)

    def run(self, plan: Srnp, label: str) -> BehaviourTrace | None:
        """Docked to charge first if the battery runs low; back to the start with colli's own
        travel modes (not measured: not the experiment's business), then the task under `plan`
        from the default parameterization. A measured
        goto that ends blocked or lost is sent again from where the robot stands, the trace and
        the clock running on (a robot that stops in a doorway for a while still gets there, late:
        that is the flaw to learn from); after `RETRIES` the run failed."""
        if self.battery < BATTERY_LOW and not self._recharge():
            return None
        s = self.start
        xy = self.robot_xy()
        if xy is None or math.hypot(xy[0] - s.x, xy[1] - s.y) > AT_START:
            if not self._mode("auto"):
                return None
            back = self._drive({"goal": [s.x, s.y, s.theta]})
            if back is None or back.status != "succeeded":
                return None
        if not self._mode(DEFAULT_MODE):
            return None
        g = self.km.place(self.goal)
        expansion = LearnedNavigation(PlanLibrary(os.devnull, {plan.task: plan}), self.km, self.robot_xy)
        args = {"goal": [g.x, g.y, g.theta], **expansion.expansion(self.goal)}
        with self.lock:
            self.samples = []
        for _ in range(RETRIES + 1):
            res = self._drive(args)
            if res is None or res.status == "succeeded" or res.reason not in ("blocked", "localization-lost"):
                break
        with self.lock:
            samples, self.samples = self.samples or [], None
        if res is None or res.status != "succeeded":
            self._failed(label, res)
            return None
        return BehaviourTrace(f"{plan.start}->{plan.goal}", samples, plan=f"v{plan.version}")


def _say(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def _progress(quiet: bool) -> Any:
    """Progress lines on stderr: the cycle's diagnosis and rule, each run, the running means."""
    state: dict[str, Any] = {"cycle": "detect", "times": {}}

    def report(kind: str, data: dict[str, Any]) -> None:
        if kind == "diagnosis":
            flaws = ", ".join(f"{f['diagnosis']} {f['severity']:.1f} s" for f in data["flaws"]) or "none"
            state["cycle"] = f"cycle {data['cycle']}"
            _say(f"{state['cycle']}: flaws of the typical run: {flaws}")
        elif kind == "revise":
            _say(f"{state['cycle']}: {data['rule']} for {data['diagnosis']}:\n{data['subplan']}")
        elif kind == "run":
            label = data["label"]
            which = "revised" if " revised " in label else "current"
            state["times"].setdefault((state["cycle"], which), []).append(data["duration"])
            means = "  ".join(
                f"{w} {sum(v) / len(v):.1f} s"
                for (c, w), v in sorted(state["times"].items())
                if c == state["cycle"]
            )
            _say(f"  {label}: {data['duration']:.1f} s   (means: {means})")
        elif kind == "run-failed":
            _say(f"  {data['label']}: FAILED (not counted)")
        elif kind == "tested":
            verdict = "accepted" if data["accepted"] else "rejected"
            _say(
                f"{state['cycle']}: {data['rule']} {verdict}: {data['local_gain_s']:+.1f} s "
                f"in the test region, p = {data['p_value']:.3f}"
            )
        elif kind == "no-revision":
            _say(f"{state['cycle']}: no applicable revision left")

    return (lambda _k, _d: None) if quiet else report


def _library(plans: str | None, command: str) -> tuple[Path, PlanLibrary | None]:
    """The plan library (`--plans`, else data/nav-plans.json); None, said why, if unreadable."""
    path = Path(plans) if plans else paths.data_dir() / "nav-plans.json"
    try:
        return path, PlanLibrary.load(path)
    except PlanLibraryError as exc:
        _say(f"rhino learn {command}: {exc}")
        return path, None


def _scenario(run: Path, start: Any, seed: int) -> Path:
    path = run / "learn-nav.yaml"
    path.write_text(
        f"name: learn-nav\nseed: {seed}\nrobot:\n  pose: [{start.x:.3f}, {start.y:.3f}, "
        f"{math.degrees(start.theta):.1f}]\n"
    )
    return path


def learn_nav(
    start: str,
    goal: str,
    revisions: int,
    runs: int,
    speed: float,
    seed: int,
    plans: str | None,
    plot: str | None,
    as_json: bool,
) -> int:
    satd = SatdMap.load()
    km = MapKnowledge(satd.to_dict())
    for place in (start, goal):
        if place not in km.places:
            _say(f"rhino learn nav: {place!r} is not a place; places: {', '.join(sorted(km.places))}")
            return 2
    if start == goal:
        _say("rhino learn nav: --from and --to are the same place")
        return 2
    library_path, library = _library(plans, "nav")
    if library is None:
        return 2
    stats_path = library_path.with_name("learning-stats.json")
    try:
        stats = RuleStats.load(stats_path)
    except ValueError as exc:
        _say(f"rhino learn nav: {exc}")
        return 2
    original = library.get(start, goal) or Srnp(start, goal)
    run = paths.run_dir()
    run.mkdir(parents=True, exist_ok=True)
    os.environ["RHINO_SRC"] = "false"  # the session sends the robot itself
    t0 = time.monotonic()
    if launch.up(speed, str(_scenario(run, km.place(start), seed)), seed, False, 60.0) != 0:
        return 1
    try:
        with BusClient("rhino-learn") as client:
            runner = BusRunner(client.bus, km, start, goal, speed)
            if not runner.goto.wait_server(20.0):
                _say("rhino learn nav: colli's goto is not reachable")
                return 1
            skeleton = Skeleton.of_map(satd)
            learner = XfrmLearn(
                runner, skeleton, stats, runs=runs, revisions=revisions, seed=seed, progress=_progress(False)
            )
            _say(f"learning {start} -> {goal} from plan v{original.version}: {runs} runs a plan per test")
            session = learner.learn(original)
    finally:
        launch.down()
    stats.save(stats_path)
    saved = session.learned is not original
    if saved:
        library.put(session.learned)
        library.save()
    wall = time.monotonic() - t0
    result = {"task": {"from": start, "to": goal}, **session.to_json(), "plan_file": str(library_path)}
    if plot:
        draw(plot, satd, skeleton, session)
    if as_json:
        print(json.dumps(result))
    else:
        _report(session, result, saved, wall)
    return 0


def show(plans: str | None) -> int:
    """`rhino learn show`: every learned plan of the library, printed as the book prints SRNPs."""
    path, library = _library(plans, "show")
    if library is None:
        return 2
    if not library.tasks():
        _say(f"no learned plans in {path}")
        return 0
    for task in library.tasks():
        start, goal = task.split("->")
        srnp = library.get(start, goal)
        assert srnp is not None
        print(f";; {task} v{srnp.version}\n{srnp.rpl()}\n")
    return 0


def _report(session: Session, result: dict[str, Any], saved: bool, wall: float) -> None:
    from rich.console import Console
    from rich.table import Table

    console = Console(file=sys.stdout)
    rows = Table(title="durations of the task (sim s), as Fig. 5.11")
    rows.add_column("")
    rows.add_column("original plan", justify="right")
    rows.add_column("learned plan", justify="right")
    for key in ("n", "min", "max", "median", "mean", "var", "std"):
        rows.add_row(key, str(result["original"][key]), str(result["learned"][key]))
    console.print(rows)
    revs = Table(title="revisions, as Fig. 5.12")
    for col in ("", "rule", "diagnosis", "applied to (region)", "accepted?", "p", "local gain s"):
        revs.add_column(col)
    for r in session.revisions:
        revs.add_row(
            str(r.cycle),
            r.rule,
            r.diagnosis,
            f"{r.subplan} {[round(c, 1) for c in r.region.to_json()]}",
            "yes" if r.accepted else "no",
            f"{r.p_value:.3f}",
            f"{r.local_gain_s:+.1f}",
        )
    console.print(revs)
    console.print(
        f"improvement {result['improvement'] * 100:.1f} % of the mean, one-sided p {result['p_value']:.3f}, "
        f"P(variance dropped) {result['variance_p']:.2f}; {session.failed_runs} failed runs; "
        f"{wall / 60:.1f} min wall"
    )
    console.print(session.learned.rpl())
    console.print(
        f"saved to {result['plan_file']}" if saved else "no revision accepted: the plan is unchanged"
    )


def draw(path: str, satd: SatdMap, skeleton: Skeleton, session: Session) -> None:
    """The skeleton, the diagnosed stretches of the first typical run, the traces of the original
    and the learned plan (circle size ~ speed, as Fig. 5.6) and the learned subplans."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, ax = plt.subplots(figsize=(12, 7))
    x0, y0 = skeleton.origin
    h, w = skeleton.occupied.shape
    r = skeleton.resolution
    ax.imshow(skeleton.occupied, origin="lower", cmap="Greys", extent=(x0, x0 + w * r, y0, y0 + h * r))
    pts = skeleton.points()
    ax.scatter(pts[:, 0], pts[:, 1], c=pts[:, 2], s=1, cmap="viridis", label="main-axes skeleton")
    for trace, colour, name in (
        (session.first_trace, "tab:red", "original"),
        (session.last_trace, "tab:blue", "learned"),
    ):
        if trace is not None:
            s = trace.samples[::5]
            ax.scatter(
                [p.x for p in s],
                [p.y for p in s],
                s=[4 + 60 * abs(p.v) for p in s],
                facecolors="none",
                edgecolors=colour,
                linewidths=0.6,
                label=f"{name} plan run",
            )
    if session.first_trace is not None:
        for f in session.flaws:
            seg = session.first_trace.samples[f.behaviour.start : f.behaviour.end]
            ax.plot([p.x for p in seg], [p.y for p in seg], color="orange", linewidth=3, alpha=0.7)
            if seg:
                ax.annotate(f.diagnosis, (seg[len(seg) // 2].x, seg[len(seg) // 2].y), color="darkorange")
    for sp in session.learned.subplans:
        g = sp.region
        ax.add_patch(
            Rectangle((g.x0, g.y0), g.x1 - g.x0, g.y1 - g.y0, fill=False, edgecolor="black", linestyle="--")
        )
        ax.annotate(sp.name, (g.x0, g.y1), fontsize=7)
        for px, py in sp.path_constraints:
            ax.plot(px, py, "ko", markersize=5)
    ax.set_aspect("equal")
    ax.set_title(f"XFRMLEARN {session.original.start} -> {session.original.goal}")
    ax.legend(loc="upper right", fontsize=7)
    fig.savefig(path, dpi=120, bbox_inches="tight")
    plt.close(fig)
