"""Monte Carlo localization on synthetic noisy scans: tracking, global localization, kidnap recovery."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from maps.satd import SatdMap
from modules.localization.mcl import Estimate, Mcl, MclParams

from . import synth

ALL_OPEN = math.radians(90.0)


def doors_open(satd: SatdMap, **overrides: float) -> dict[str, float]:
    doors = {n: ALL_OPEN for n in satd.doors}
    doors.update(overrides)
    return doors


def pose_error(e: Estimate, pose: tuple[float, float, float]) -> tuple[float, float]:
    return math.hypot(e.x - pose[0], e.y - pose[1]), math.degrees(synth.angle_diff(e.theta, pose[2]))


def confident(e: Estimate) -> bool:
    """What the plans read as "localized": one maximum, and a narrow one."""
    return e.ambiguity == 1 and e.accuracy < 0.3


def test_tracking_hallway_into_office_with_odometry_drift(satd: SatdMap) -> None:
    rng = np.random.default_rng(7)
    segs = synth.segments(satd, doors_open(satd, **{"A-118": 0.0, "A-117": math.radians(75.0)}))
    path = synth.waypoints_path([(19.0, 10.6), (24.0, 10.6), (24.0, 6.0), (22.0, 4.5)], 0.1)
    mcl = Mcl.from_map(satd, seed=7)
    mcl.init_pose(*path[0], sigma=(0.05, math.radians(2.0)))
    odom = path[0]
    errors, headings = [], []
    for a, b in zip(path[:-1], path[1:]):
        d = synth.relative(a, b)  # true motion; odometry: 1% scale bias, 2% noise, 1 deg/m heading drift
        noisy = (
            d[0] * (1.01 + rng.normal(0, 0.02)),
            d[1] + rng.normal(0, 0.002),
            d[2] * (1 + rng.normal(0, 0.02)) + math.radians(1.0) * abs(d[0]),
        )
        odom = synth.compose(odom, noisy)
        mcl.update_odometry(odom)
        mcl.update_scan(*synth.scan(segs, b, rng))
        err, herr = pose_error(mcl.estimate(), b)
        errors.append(err)
        headings.append(herr)
    print(
        f"tracking over {len(errors)} steps: "
        f"mean {np.mean(errors) * 100:.1f} cm, max {np.max(errors) * 100:.1f} cm, "
        f"heading mean {np.mean(headings):.2f} deg, max {np.max(headings):.2f} deg"
    )
    assert np.mean(errors) <= 0.05
    assert np.mean(headings) <= 2.0
    assert np.max(errors) <= 0.15
    e = mcl.estimate()
    assert confident(e) and e.n_particles <= 1000  # KLD keeps few particles when converged


def _rotate_in_place(mcl: Mcl, segs, pose, rng, steps: int):
    """Global localization while turning on the spot, 10 degrees per scan; yields estimates."""
    for i in range(steps):
        if i:
            d = (0.0, 0.0, math.radians(10.0))
            pose = synth.compose(pose, d)
            mcl.move(d)
        mcl.update_scan(*synth.scan(segs, pose, rng))
        yield pose, mcl.estimate()


def test_global_localization_converges_in_an_office(satd: SatdMap) -> None:
    rng = np.random.default_rng(3)
    segs = synth.segments(
        satd, doors_open(satd, **{"A-120": 0.0})
    )  # a closed office: only its furniture tells
    mcl = Mcl.from_map(satd, seed=3)
    mcl.init_global()
    assert mcl.xs.size > 50_000
    first = mcl.estimate()
    assert not confident(first)
    found = None
    for i, (pose, e) in enumerate(_rotate_in_place(mcl, segs, (10.6, 5.5, 0.3), rng, 15)):
        err, herr = pose_error(e, pose)
        if confident(e):
            assert err < 0.1 and herr < 2.0, f"confidently wrong at update {i}: {err:.2f} m, {herr:.1f} deg"
            found = i if found is None else found
    print(
        f"office: localized after {found} updates, "
        f"final error {err * 100:.1f} cm / {herr:.2f} deg, {e.n_particles} particles"
    )
    assert found is not None and found <= 10
    assert err < 0.05 and herr < 1.0


def test_global_localization_in_the_symmetric_hallway_is_honest(satd: SatdMap) -> None:
    """Around x = 15 the hallway looks almost the same turned by 180 degrees: the belief may stay
    ambiguous, but it must never claim a wrong pose."""
    rng = np.random.default_rng(5)
    segs = synth.segments(satd, doors_open(satd))
    mcl = Mcl.from_map(satd, seed=5)
    mcl.init_global()
    ambiguous = 0
    for pose, e in _rotate_in_place(mcl, segs, (15.0, 10.6, 0.0), rng, 25):
        err, herr = pose_error(e, pose)
        if confident(e):
            assert err < 0.1 and herr < 2.0, f"confidently wrong: {err:.2f} m, {herr:.1f} deg"
        else:
            ambiguous += 1
    print(
        f"hallway: {ambiguous} of 25 updates not localized; "
        f"final ambiguity {e.ambiguity}, accuracy {e.accuracy:.2f} m"
    )
    assert ambiguous >= 3  # it does not pretend to know at once


def test_kidnap_by_70_degrees_is_detected_and_recovered(satd: SatdMap) -> None:
    rng = np.random.default_rng(11)
    segs = synth.segments(satd, doors_open(satd))
    mcl = Mcl.from_map(satd, seed=11)
    pose = (24.0, 10.6, math.pi)
    mcl.init_pose(*pose, sigma=(0.05, 0.03))
    for _ in range(20):  # drive west, tracking
        d = (0.1, 0.0, 0.0)
        pose = synth.compose(pose, d)
        mcl.move(d)
        mcl.update_scan(*synth.scan(segs, pose, rng))
    before = mcl.estimate()
    assert confident(before) and pose_error(before, pose)[0] < 0.05
    pose = (pose[0], pose[1], pose[2] - math.radians(70.0))  # turned by hand: odometry does not see it
    detected = recovered = None
    for i in range(40):
        d = (0.0, 0.0, math.radians(3.0))
        pose = synth.compose(pose, d)
        mcl.move(d)
        mcl.update_scan(*synth.scan(segs, pose, rng))
        e = mcl.estimate()
        err, herr = pose_error(e, pose)
        if detected is None and not confident(e):
            detected = i
        if detected is not None and recovered is None and confident(e) and err < 0.1 and herr < 2.0:
            recovered = i
    print(
        f"kidnap: detected after {detected} updates, "
        f"recovered after {recovered}; final {err * 100:.1f} cm / {herr:.2f} deg"
    )
    assert detected is not None and detected <= 5
    assert recovered is not None and recovered <= 30
    assert confident(e) and err < 0.1 and herr < 2.0


def test_two_hypotheses_give_ambiguity_two_and_accuracy_is_the_maximum_diameter(satd: SatdMap) -> None:
    mcl = Mcl.from_map(satd, seed=1)
    mcl.init_hypotheses(
        [(5.0, 10.6, 0.0, 0.6), (25.0, 10.6, math.pi, 0.4)], sigma=(0.1, math.radians(3.0)), n=4000
    )
    e = mcl.estimate()
    assert e.ambiguity == 2
    assert e.best_weight == pytest.approx(0.6, abs=0.05)
    assert (e.x, e.theta) == (pytest.approx(5.0, abs=0.02), pytest.approx(0.0, abs=0.01))
    assert e.accuracy == pytest.approx(4 * 0.1, rel=0.15)  # 4 std along the major axis
    assert e.cov.shape == (3, 3)


def test_a_robot_told_its_pose_and_turned_while_standing_is_searched_for_where_it_stands(
    satd: SatdMap,
) -> None:
    """Real scans of the world (its noise, dropouts and spurious readings), recorded in the standing
    kidnap of tests/integration/test_navigation.py: the robot, told it stands at (20, 10.6, 180 deg),
    is turned to -110 deg right after the first scan and then stands still.

    The told pose is the place to search: a filter that injects its recovery particles uniformly
    (as it did while a standing robot's maximum stayed just wider than the anchor criterion) rarely
    samples the true pose and settles in a look-alike stretch of the hallway or its mirror image.
    """
    data = np.load(Path(__file__).parent / "data" / "kidnap_standing_scans.npz")
    angles = -math.pi + math.radians(1.0) * np.arange(360)
    truth = (20.0, 10.6, math.radians(-110.0))
    for seed in range(4):
        mcl = Mcl.from_map(satd, seed=seed)
        mcl.init_pose(
            20.0, 10.6, math.pi, sigma=(0.1, math.radians(5.0))
        )  # what `rhino up --scenario` tells it
        for ranges in data["ranges"][::5]:  # the node's standing cadence: a scan every 0.5 s, weight 0.25
            mcl.update_scan(ranges.astype(float), angles, 0.25)
            e = mcl.estimate()
            err, herr = pose_error(e, truth)
            assert not (confident(e) and (err > 0.2 or herr > 5.0)), (
                f"seed {seed}: confidently wrong, {err:.2f} m, {herr:.0f} deg"
            )
        print(
            f"seed {seed}: {err:.2f} m, {herr:.1f} deg off; "
            f"ambiguity {e.ambiguity}, accuracy {e.accuracy:.2f} m"
        )
        assert err < 0.3 and herr < 5.0


def test_a_turned_robot_keeps_its_true_pose_against_its_facing_twin_at_the_cheapest_level(
    satd: SatdMap,
) -> None:
    """The standing kidnap of the integration test, with the sensor update at its cheapest level
    (every 12th beam, at most 1500 particles: a loaded machine). At (20, 10.6) turned to -110 deg
    the robot has a twin about half a metre west facing 70 deg that fits the scan almost as well.
    Before the sensor resetting, a quarter of the seeds found only the twin while standing, and
    one of them still held it, confidently, after a metre of driving (CI, and 1 in 100 here)."""
    segs = synth.segments(satd, doors_open(satd))
    truth = (20.0, 10.6, math.radians(-110.0))
    masses = []
    for seed in range(8):
        rng = np.random.default_rng(1000 + seed)
        mcl = Mcl.from_map(satd, params=MclParams(beam_step=12, n_max=1500), seed=seed)
        mcl.init_pose(20.0, 10.6, math.pi, sigma=(0.1, math.radians(5.0)))
        mcl.update_scan(*synth.scan(segs, (20.0, 10.6, math.pi), rng))
        for _ in range(6):  # 3 s standing after the turn, at the node's idle cadence and weight
            mcl.update_scan(*synth.scan(segs, truth, rng), 0.25)
        e = mcl.estimate()
        masses.append(
            sum(
                h.weight
                for h in e.hypotheses
                if math.hypot(h.x - truth[0], h.y - truth[1]) < 0.6
                and abs(synth.angle_diff(h.theta, truth[2])) < math.radians(10.0)
            )
        )
    print("mass of the true pose after 3 s standing:", [round(m, 2) for m in masses])
    assert min(masses) >= 0.5


def test_the_scan_seeds_only_poses_that_explain_it_better_than_the_anchor(satd: SatdMap) -> None:
    """Sensor resetting on the recorded scans of the standing kidnap: searched around the pose
    the robot was turned away from, the seeds include the true pose and its facing twin; searched
    around the true pose (a tracking robot whose fit dipped), nothing is seeded, so no look-alike
    shows up as a second maximum (which the plans would relocalize on)."""
    data = np.load(Path(__file__).parent / "data" / "kidnap_standing_scans.npz")
    ranges = data["ranges"][-1].astype(float)
    angles = -math.pi + math.radians(1.0) * np.arange(360)
    mcl = Mcl.from_map(satd, seed=0)
    truth = (20.0, 10.6, math.radians(-110.0))
    seeds = mcl._scan_peaks(ranges, angles, (20.0, 10.6, math.pi))
    near_truth = [
        s
        for s in seeds
        if math.hypot(s[0] - truth[0], s[1] - truth[1]) < 0.3
        and abs(synth.angle_diff(s[2], truth[2])) < math.radians(5.0)
    ]
    twins = [s for s in seeds if abs(synth.angle_diff(s[2], truth[2] + math.pi)) < math.radians(10.0)]
    assert near_truth and twins, np.round(seeds, 2)
    person = np.where(np.abs(angles - 0.3) < 0.15, 0.6, ranges)  # someone standing 0.6 m away spoils the fit
    assert mcl._scan_peaks(person, angles, truth).size == 0


def test_a_global_belief_that_narrowed_on_a_twin_office_gets_the_look_alikes_back_once(satd: SatdMap) -> None:
    """The offices repeat every 4.05 m. A carried robot standing at the hallway's north wall,
    (17, 12.1) facing -110 deg, looks the same 4.05 m east and west; CI saw the belief narrow on
    the western twin and a 0.5 m move "confirm" it. The recheck puts the places the global
    search held back into the belief, once, so the true one can win again."""
    rng = np.random.default_rng(21)
    segs = synth.segments(satd, doors_open(satd, **{"A-113": 0.0}))
    truth = (17.0, 12.1, math.radians(-110.0))
    mcl = Mcl.from_map(satd, seed=21)
    mcl.init_global()
    for _ in range(6):  # the 3 s of settling from the uniform belief, standing
        mcl.update_scan(*synth.scan(segs, truth, rng), 0.25)
    for _ in range(17):  # a 0.5 m exploring move
        truth = synth.compose(truth, (0.03, 0.0, 0.0))
        mcl.move((0.03, 0.0, 0.0))
        mcl.update_scan(*synth.scan(segs, truth, rng))
    twin = (truth[0] - 4.05, truth[1], truth[2])
    mcl.init_hypotheses([(*twin, 1.0)], sigma=(0.05, math.radians(2.0)))  # what the scans got wrong in CI
    assert mcl.estimate().ambiguity == 1
    put_back = mcl.recheck_rivals()
    e = mcl.estimate()
    near_truth = [
        h for h in e.hypotheses if math.hypot(h.x - truth[0], h.y - truth[1]) < 0.5 and h.weight >= 0.05
    ]
    best = [
        (round(h.x, 1), round(h.y, 1), round(math.degrees(h.theta)), round(h.weight, 2))
        for h in e.hypotheses[:5]
    ]
    print(f"{put_back} places put back; ambiguity {e.ambiguity}; hypotheses {best}")
    assert put_back >= 1 and e.ambiguity >= 2 and near_truth
    for _ in range(10):  # the scans decide between them again
        mcl.update_scan(*synth.scan(segs, truth, rng), 0.25)
    e = mcl.estimate()
    assert not (confident(e) and math.hypot(e.x - twin[0], e.y - twin[1]) < 0.5), (
        "the twin won again against the true place"
    )
    assert mcl.recheck_rivals() == 0  # once per global spell
    mcl.init_global()
    mcl.init_pose(*truth)
    assert mcl.recheck_rivals() == 0  # a pose told is not rechecked
