"""Resource-adaptive search (§6.4.3, Fig. 6.13): informed and uninformed plans, with and without a deadline.

Run from the repository root: `python bench/search.py [--placements N] [--seed S] [--plot FILE]`.

The task is the book's "look for the red letter, I need it in ten minutes; it is probably in
A-120, next to Michael's desk, or in A-111", as hints: 0.6 next-to michael-desk in A-120, 0.3 in
A-111 (anywhere in the room), the remaining 0.1 anywhere in the rooms and the hallway. The robot
starts at its usual place in A-117. Four regimes, lettered as in Fig. 6.13:

  (a) uninformed (plans with the uniform prior), no deadline — minimise the expected time to find
  (b) informed (plans with the hints), no deadline
  (c) uninformed, 10-minute deadline — maximise P(found by the deadline)
  (d) informed, 10-minute deadline

For each: the plan's generation time (wall), then N letters placed at random from the hint
distribution (the truth, the same placements for every regime) and the plan executed on each:
the robot travels along the plan at the planned travel times, and each look finds the letter
when it lies in a cell the look sees, with that cell's detection probability (drawn with the
seed). Printed: P(found), mean and median time to find (found letters), P(found by 10 min), and
the plan's own expectation under the hints (E[T], P by 10 min) beside the simulated figures.

Targets (PASS/MISS; the benchmark does not fail): informed mean time to find <= 50 % of the
uninformed one (no deadline); with the deadline, the deadline plan's P(found by 10 min) >= the
deadline-free plan's (informed and uninformed); every plan generated in <= 2 s.

Also printed: the detection model against the camera renderer and the Recipe colour segmentation
(red letters on the hallway floor at 1..8 m), and the two replanning cases — A-120's door found
closed (Fig. 6.15) and the first viewpoint blocked (Fig. 6.14).
"""

from __future__ import annotations

import os

for _var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import math  # noqa: E402
import statistics  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import numpy as np  # noqa: E402

from maps.satd import SatdMap  # noqa: E402
from modules.recipe.operators.blobs import find_blobs  # noqa: E402
from modules.recipe.operators.colour import colour_mask  # noqa: E402
from modules.recipe.tasks.camera import CameraModel  # noqa: E402
from src_agent.search.hints import Hint, PriorGrid, prior_grid  # noqa: E402
from src_agent.search.planner import (  # noqa: E402
    SearchPlan,
    SearchState,
    alternative_viewpoint,
    plan_from_order,
    plan_search,
    replan_without_room,
)
from src_agent.search.space import SearchSpace  # noqa: E402
from src_agent.search.travel import GridTravelTime  # noqa: E402
from src_agent.search.viewpoints import (  # noqa: E402
    TILT,
    ViewpointSet,
    build_viewpoints,
    detection_probability,
    letter_pixels,
)
from world.camera import CameraRenderer, CameraView, ItemView  # noqa: E402

HINTS = (Hint("A-120", "next-to", "michael-desk", 0.6), Hint("A-111", None, None, 0.3))
DEADLINE = 600.0  # s: "I need it in ten minutes"
TARGET_RATIO = 0.5
TARGET_GENERATION_S = 2.0
REGIMES = (  # (letter, informed, deadline)
    ("a", False, None),
    ("b", True, None),
    ("c", False, DEADLINE),
    ("d", True, DEADLINE),
)


def verdict(ok: bool) -> str:
    return "PASS" if ok else "MISS"


def regime_name(informed: bool, deadline: float | None) -> str:
    limit = f"{deadline / 60:.0f}-minute deadline" if deadline else "no deadline"
    return f"{'informed' if informed else 'uninformed'}, {limit}"


def simulate(plan: SearchPlan, vs: ViewpointSet, cells: list[int], draws: np.ndarray) -> list[float | None]:
    """Time at which each letter (in `cells`) is found by executing `plan`, None if never.

    `draws[i, look]` decides whether `look` sees letter i (it does when the draw is below the
    detection probability): the same draws for every plan, so that plans differ by their looks only.
    """
    by_cell = vs.detection.tocsc()
    schedule = plan.schedule()
    out: list[float | None] = []
    for i, cell in enumerate(cells):
        column = by_cell[:, cell]
        p = dict(zip(column.indices.tolist(), column.data.tolist()))
        out.append(next((t for t, look in schedule if draws[i, look] < p.get(look, 0.0)), None))
    return out


def detection_check(satd: SatdMap) -> None:
    """The detection model beside what the renderer and the Recipe colour segmentation make of
    red letters on the hallway floor (camera at tilt TILT, 320 x 240, light 0.7..1.3)."""
    renderer = CameraRenderer(satd, seed=1)
    doors = {n: math.pi / 2 for n in satd.doors}
    cam = CameraModel()
    rng = np.random.default_rng(0)
    print("detection model vs renderer (red letter on the hallway floor, found = a red blob of at least")
    print("a fifth of the expected area and 4 px, the operators' rule):")
    print(f"  {'range m':>7}  {'area px':>7}  {'model P':>7}  {'rendered found':>14}")
    for d in (1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0):
        pts = np.array([[2.0 + d, 10.6, 0.0]])
        area = float(letter_pixels(cam, (2.0, 10.6, 0.0), pts)[0])
        found, n = 0, 8
        for _ in range(n):
            bearing = rng.uniform(-0.4, 0.4)
            lx, ly = 2.0 + d * math.cos(bearing), 10.6 + d * math.sin(bearing)
            img = renderer.render(
                CameraView(2.0, 10.6, 0.0, 0.0, TILT),
                doors,
                [ItemView("l", "letter", "red", lx, ly, 0.0)],
                [],
                light=float(rng.uniform(0.7, 1.3)),
            )
            found += bool(find_blobs(colour_mask(img, "red"), max(int(0.2 * area), 4)))
        model = float(detection_probability(np.array([area]))[0])
        print(f"  {d:7.1f}  {area:7.0f}  {model:7.2f}  {found:>10d}/{n}")


def replanning(
    satd: SatdMap, prior: PriorGrid, vs: ViewpointSet, travel: GridTravelTime, start: tuple[float, float]
) -> None:
    """Fig. 6.15: A-120's door is found closed on arrival; Fig. 6.14: the first viewpoint is blocked."""
    state = SearchState(prior, vs, travel, start, DEADLINE)
    first = state.plan().steps[0]
    door = satd.doors["A-120"].hallway_side()
    at_door = SearchState(prior, vs, travel, door, DEADLINE, elapsed_s=travel(start, door))
    t = time.perf_counter()
    closed, replanned = replan_without_room(at_door, "A-120")
    took = time.perf_counter() - t
    rooms = list(dict.fromkeys(s.viewpoint.region for s in replanned.steps))
    print(
        f"A-120's door found closed at {at_door.elapsed_s:.0f} s: replanned in {took:.2f} s; "
        f"P(in A-111) now {closed.prior.p_room('A-111'):.2f}; {len(replanned.steps)} steps, rooms in order "
        f"{', '.join(rooms[:5])} ...; P(found in the {DEADLINE - at_door.elapsed_s:.0f} s left) "
        f"{replanned.p_found_by_deadline:.2f}"
    )
    alt = alternative_viewpoint(state, first.viewpoint, {first.viewpoint.id}, first.looks)
    where = f"({alt.x:.1f}, {alt.y:.1f}) in {alt.region}" if alt else "none: the search action fails"
    print(
        f"first viewpoint ({first.viewpoint.x:.1f}, {first.viewpoint.y:.1f}) in {first.viewpoint.region} "
        f"blocked: alternative viewpoint {where}"
    )


def plot(
    path: str,
    satd: SatdMap,
    start: tuple[float, float],
    plans: dict[str, tuple[PriorGrid, SearchPlan, SearchPlan, str]],
) -> None:
    """Four panels as Fig. 6.13: the planning prior over the map (one brightness scale for all:
    the square root of the mass per cell) and the viewpoints in the order of the plan."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Rectangle

    fig, axes = plt.subplots(2, 2, figsize=(16, 11.6), constrained_layout=True)
    bx0, by0, bx1, by1 = satd.bounds
    top = max(float(np.sqrt(prior.array).max()) for prior, _, _, _ in plans.values())
    for ax, (letter, (prior, plan, judged, title)) in zip(axes.ravel(), plans.items()):
        ax.imshow(
            np.sqrt(prior.array),
            origin="lower",
            extent=(bx0, bx1, by0, by1),
            cmap="magma",
            vmin=0.0,
            vmax=top,
            interpolation="nearest",
        )
        for b in satd.walls:
            ax.add_patch(Rectangle((b.x0, b.y0), b.x1 - b.x0, b.y1 - b.y0, color="#9ab"))
        for f in satd.furniture.values():
            x0, y0, x1, y1 = f.footprint()
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ec="#7d8", lw=0.8))
        for room in satd.rooms.values():
            cx = (room.region.x0 + room.region.x1) / 2
            y = room.region.y0 + 0.4 if room.side == "south" else room.region.y1 - 0.9
            ax.text(cx, y, room.name, color="white", ha="center", fontsize=10, weight="bold")
        ax.text(1.0, 12.3, "hallway", color="white", fontsize=10, weight="bold")
        xs, ys = _route(satd, [start, *(s.viewpoint.xy for s in plan.steps)])
        ax.plot(xs, ys, color="#39f", lw=1.2, alpha=0.9)
        pts = np.array([s.viewpoint.xy for s in plan.steps])
        ax.scatter(
            pts[:, 0],
            pts[:, 1],
            c=np.arange(len(pts)),
            cmap="viridis",
            s=[16 + 10 * len(s.looks) for s in plan.steps],
            edgecolors="white",
            linewidths=0.5,
            zorder=3,
        )
        for i in range(0, len(pts), max(1, len(pts) // 12)):
            ax.annotate(
                str(i + 1), pts[i], color="white", fontsize=8, xytext=(3, 3), textcoords="offset points"
            )
        ax.plot(*start, marker="*", color="yellow", ms=14, zorder=4)
        ax.set_title(
            f"({letter}) {title}\n{len(plan.steps)} viewpoints; under the hints E[T] "
            f"{judged.expected_time_to_find:.0f} s, P(found by 10 min) {judged.p_found_by_deadline:.2f}",
            fontsize=11,
        )
        ax.set_xlim(bx0, bx1)
        ax.set_ylim(by0, by1)
        ax.set_aspect("equal")
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
    fig.suptitle(
        "Search plans for the red letter (hints: 0.6 next to Michael's desk in A-120, 0.3 in A-111; "
        "start ★ in A-117).\nBrightness: the prior the plan was made with; viewpoints coloured by order "
        "(numbered), dot size = looks",
        fontsize=12,
    )
    fig.savefig(path, dpi=110)
    print(f"wrote {path}")


def _route(satd: SatdMap, points: list[tuple[float, float]]) -> tuple[list[float], list[float]]:
    """The route through `points`, each leg between regions drawn through the doorways on its way."""
    xs, ys = [points[0][0]], [points[0][1]]
    for a, b in zip(points, points[1:]):
        ra, rb = satd.room_of(*a), satd.room_of(*b)
        for room in (ra, rb) if ra != rb else ():
            if room in satd.doors:
                door = satd.doors[room]
                inner, outer = door.hallway_side(-0.6), door.hallway_side(0.6)
                legs = [inner, outer] if room == ra else [outer, inner]
                xs += [p[0] for p in legs]
                ys += [p[1] for p in legs]
        xs.append(b[0])
        ys.append(b[1])
    return xs, ys


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--placements", type=int, default=500, help="letters placed from the hints (>= 50)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--plot", metavar="FILE", help="draw the four plans over the prior (matplotlib)")
    args = ap.parse_args()
    satd = SatdMap.load("a-wing")
    start = (satd.robot_start[0], satd.robot_start[1])
    t = time.perf_counter()
    space = SearchSpace.from_map(satd)
    vs = build_viewpoints(satd, space)
    t_vs = time.perf_counter() - t
    t = time.perf_counter()
    travel = GridTravelTime(satd)
    t_tr = time.perf_counter() - t
    prior = prior_grid(HINTS, satd, space=space)
    print(
        f"search space: {space.size} cells of {space.resolution} m; {len(vs.viewpoints)} viewpoints x "
        f"{vs.looks} looks ({vs.look_s:.2f} s each), {vs.detection.nnz} (look, cell) pairs: {t_vs:.2f} s; "
        f"travel times (13 door navigation functions): {t_tr:.2f} s (both once per map and door beliefs)"
    )
    print(
        "hints: "
        + "; ".join(h.text() for h in HINTS)
        + f"; the rest ({1 - sum(h.probability for h in HINTS):.1f}) "
        "uniform over the rooms and the hallway"
    )
    print("prior by room: " + ", ".join(f"{r} {prior.p_room(r):.3f}" for r in ("A-120", "A-111", "hallway")))
    detection_check(satd)
    rng = np.random.default_rng(args.seed)
    cells = [space.cell_at(*prior.sample(rng)) for _ in range(args.placements)]
    draws = rng.random((args.placements, vs.n_looks))
    print(
        f"\n{args.placements} letters placed from the hint distribution (seed {args.seed}); "
        f"start {start} in A-117"
    )
    header = (
        f"{'regime':<34} {'gen s':>5} {'steps':>5} {'looks':>5} {'end s':>6} {'P(found)':>8} {'mean s':>7} "
        f"{'median s':>8} {'P(<=10min)':>10} | {'plan: E[T] s':>12} {'P(<=10min)':>10}"
    )
    print(header)
    print("-" * len(header))
    rows: dict[str, dict[str, float]] = {}
    drawn: dict[str, tuple[PriorGrid, SearchPlan, SearchPlan, str]] = {}
    for letter, informed, deadline in REGIMES:
        plan = plan_search(prior, vs, start, travel, deadline, informed)
        judged = plan_from_order(
            prior, vs, start, travel, [(s.viewpoint.id, s.looks) for s in plan.steps], DEADLINE
        )
        times = simulate(plan, vs, cells, draws)
        found = [t for t in times if t is not None]
        row = {
            "gen": plan.generation_s,
            "p": len(found) / len(times),
            "mean": statistics.fmean(found) if found else math.inf,
            "median": statistics.median(found) if found else math.inf,
            "p_dl": sum(t <= DEADLINE for t in found) / len(times),
            "model_p_dl": judged.p_found_by_deadline,
        }
        rows[letter] = row
        name = f"({letter}) {regime_name(informed, deadline)}"
        print(
            f"{name:<34} {row['gen']:5.2f} {len(plan.steps):5d} {sum(len(s.looks) for s in plan.steps):5d} "
            f"{plan.duration_s:6.0f} {row['p']:8.3f} {row['mean']:7.1f} {row['median']:8.1f} "
            f"{row['p_dl']:10.3f} | "
            f"{judged.expected_time_to_find:12.1f} {judged.p_found_by_deadline:10.3f}"
        )
        drawn[letter] = (
            prior if informed else prior.uniform(),
            plan,
            judged,
            regime_name(informed, deadline),
        )
    ratio = rows["b"]["mean"] / rows["a"]["mean"]
    print(
        f"\ninformed mean time to find {rows['b']['mean']:.1f} s = {ratio:.0%} of uninformed "
        f"{rows['a']['mean']:.1f} s (target <= {TARGET_RATIO:.0%}) {verdict(ratio <= TARGET_RATIO)}"
    )
    for free, bound, who in (("a", "c", "uninformed"), ("b", "d", "informed")):
        sim_ok = rows[bound]["p_dl"] >= rows[free]["p_dl"]
        model_ok = rows[bound]["model_p_dl"] >= rows[free]["model_p_dl"] - 1e-9
        print(
            f"{who}: P(found by 10 min) with the deadline plan {rows[bound]['p_dl']:.3f} (plan "
            f"{rows[bound]['model_p_dl']:.3f}) vs the deadline-free plan {rows[free]['p_dl']:.3f} (plan "
            f"{rows[free]['model_p_dl']:.3f}) (target >=) {verdict(sim_ok and model_ok)}"
        )
    slowest = max(r["gen"] for r in rows.values())
    print(
        f"plan generation: slowest {slowest:.2f} s (target <= {TARGET_GENERATION_S:.0f} s) "
        f"{verdict(slowest <= TARGET_GENERATION_S)}"
    )
    print()
    replanning(satd, prior, vs, travel, start)
    if args.plot:
        plot(args.plot, satd, start, drawn)


if __name__ == "__main__":
    main()
