"""XFRMLEARN's analyze step: behaviour flaws diagnosed from a behaviour trace (book §5.4.1, Fig. 5.8).

The robot has no deep model of why its navigation is slow — the behaviour comes from the interplay
of its dynamics, its sensing, colli's parameters and its surroundings. It has heuristic rules
instead: narrow passages may cause low translational velocity or stopping, close obstacles may too,
and in free space it may drive slower than it could (MAY_CAUSE, D-1..D-5). The analysis cuts the
trace into behaviour feature subtraces (what the robot did) and environment feature subtraces
(where it was, judged by the main-axes skeleton's perceived narrowness) and calls a behaviour
stretch a flaw when an environment stretch that may cause it covers more than θ of it.

Each sample stands for the interval up to the next one; a stretch's duration and length are those
of its samples' intervals, so a stop of 2 s at 10 Hz is 2 s long whatever the sampling.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from maps import b21
from modules.colli.travel_modes import MODES
from src_agent.learning.skeleton import ROBOT_DIAMETER, Skeleton
from src_agent.learning.trace import (
    CLOSE_OBSTACLE,
    FREE_SPACE,
    LOW_T_VEL,
    NARROW_PASSAGE,
    SLOWER_THAN_POSSIBLE,
    STOPPING,
    TURNING_IN_PLACE,
    BehaviourFlaw,
    BehaviourTrace,
    Subtrace,
)


def _mode_speeds() -> dict[str, float]:
    return {name: mode.max_speed for name, mode in MODES.items()}


@dataclass(frozen=True)
class AnalysisParams:
    """The thresholds of the analyze step; the book says they should be learned, these are guesses."""

    low_speed: float = 0.25  # m/s: driving below this (and not stopped or turning) is LOW_T_VEL
    stop_speed: float = 0.03  # m/s: below this the robot stands (STOPPING)
    min_stop: float = 0.4  # s a stop must last to count: colli's brief halts are not stops
    turn_rate: float = 0.35  # rad/s: above this while nearly standing is TURNING_IN_PLACE
    turn_speed: float = 0.08  # m/s: "nearly standing" for turning in place
    min_duration: float = 1.0  # s: shorter behaviour stretches (other than stops) are noise
    reference_speed: float = 0.6  # m/s: the speed the robot could keep; severity is time lost to it
    free_space_factor: float = 2.0  # narrowness above this many robot diameters is FREE_SPACE
    close_obstacle: float = 0.25  # m beyond the robot's radius: nearer is CLOSE_OBSTACLE (if not narrow)
    # SLOWER_THAN_POSSIBLE (D-5): in free space the robot almost reaches the target speed of its
    # travel mode (this share of it or more), a target below what free space would allow
    slower_fraction: float = 0.8
    free_speed: float = 0.8  # m/s the robot could keep in free space; D-5's severity is time lost to it
    mode_max_speed: Mapping[str, float] = field(default_factory=_mode_speeds)  # colli's travel modes
    explainability: float = 0.5  # θ of Fig. 5.8: the overlap an explanation must exceed


# MayCause(environment feature, behaviour feature) -> the diagnosis it licenses (book D-1..D-5).
MAY_CAUSE: dict[tuple[str, str], str] = {
    (NARROW_PASSAGE, LOW_T_VEL): "D-1",
    (NARROW_PASSAGE, STOPPING): "D-2",
    (CLOSE_OBSTACLE, LOW_T_VEL): "D-3",
    (CLOSE_OBSTACLE, STOPPING): "D-4",
    (FREE_SPACE, SLOWER_THAN_POSSIBLE): "D-5",
}


def behaviour_subtraces(
    trace: BehaviourTrace, skeleton: Skeleton, params: AnalysisParams = AnalysisParams()
) -> list[Subtrace]:
    """The maximal stretches of LOW_T_VEL, STOPPING, TURNING_IN_PLACE and SLOWER_THAN_POSSIBLE.

    The features are exclusive per sample — turning in place is not also a stop, a stop not also
    slow driving — so that no lost second is counted twice. Severity is the time the stretch lost:
    for stops and turns in place their duration, for driving the duration minus the time the
    stretch's length takes at `reference_speed` (at least 0).
    """
    if len(trace.samples) < 2:
        return []
    masks = _behaviour_masks(trace, _environment_masks(trace, skeleton, params)[FREE_SPACE], params)
    out: list[Subtrace] = []
    for feature, mask in masks.items():
        shortest = params.min_stop if feature == STOPPING else params.min_duration
        for start, end in _runs(mask):
            duration = _duration(trace, start, end)
            if duration < shortest:
                continue
            out.append(Subtrace(feature, start, end, _severity(trace, feature, start, end, params)))
    return sorted(out, key=lambda s: s.start)


def environment_subtraces(
    trace: BehaviourTrace, skeleton: Skeleton, params: AnalysisParams = AnalysisParams()
) -> list[Subtrace]:
    """The maximal stretches in a NARROW_PASSAGE, CLOSE to an OBSTACLE, or in FREE_SPACE."""
    if not trace.samples:
        return []
    masks = _environment_masks(trace, skeleton, params)
    out = [Subtrace(f, start, end) for f, mask in masks.items() for start, end in _runs(mask)]
    return sorted(out, key=lambda s: s.start)


def diagnose(
    trace: BehaviourTrace, skeleton: Skeleton, params: AnalysisParams = AnalysisParams()
) -> list[BehaviourFlaw]:
    """The behaviour flaws of `trace` by the rule of Fig. 5.8, the most costly first.

    A behaviour subtrace is a flaw when an environment subtrace that may cause it (MAY_CAUSE)
    covers more than θ of its samples. Per behaviour subtrace and diagnosis only the best-explaining
    environment subtrace is kept. Ranked by severity × explainability: the expected gain.
    """
    behaviours = behaviour_subtraces(trace, skeleton, params)
    environments = environment_subtraces(trace, skeleton, params)
    best: dict[tuple[Subtrace, str], BehaviourFlaw] = {}
    for b in behaviours:
        for e in environments:
            diagnosis = MAY_CAUSE.get((e.feature, b.feature))
            if diagnosis is None:
                continue
            degree = b.overlap(e)
            if degree <= params.explainability:
                continue
            key = (b, diagnosis)
            if key not in best or degree > best[key].explainability:
                best[key] = BehaviourFlaw(diagnosis, b, e, b.severity, degree)
    return sorted(best.values(), key=lambda f: f.severity * f.explainability, reverse=True)


def passage_points(
    trace: BehaviourTrace, flaw: BehaviourFlaw, skeleton: Skeleton
) -> tuple[tuple[float, float], tuple[float, float]]:
    """NavigationStep(?subtrace, traverseNarrowPassage(?p1, ?p2)): where the explaining passage
    begins and ends on the skeleton — the skeleton points nearest the explanation's first and last
    samples. Rule R-1 puts its path constraints there, on the passage's axis rather than wherever
    the robot happened to swerve."""
    e = flaw.explanation
    first, last = trace.samples[e.start], trace.samples[e.end - 1]
    p1, p2 = skeleton.nearest(first.x, first.y), skeleton.nearest(last.x, last.y)
    return (p1[0], p1[1]), (p2[0], p2[1])


# ---------------------------------------------------------------------- internals
def _environment_masks(
    trace: BehaviourTrace, skeleton: Skeleton, params: AnalysisParams
) -> dict[str, np.ndarray]:
    """Per sample: in a narrow passage, close to an obstacle (outside passages), in free space.

    Free space excludes closeness: a small box in a wide hall leaves the skeleton wide but the robot
    still passes the box close."""
    xs = np.array([s.x for s in trace.samples])
    ys = np.array([s.y for s in trace.samples])
    narrowness = skeleton.narrowness_many(xs, ys)
    narrow = narrowness < ROBOT_DIAMETER
    close = (skeleton.clearance_many(xs, ys) < b21.RADIUS + params.close_obstacle) & ~narrow
    free = (narrowness > params.free_space_factor * ROBOT_DIAMETER) & ~close
    return {NARROW_PASSAGE: narrow, CLOSE_OBSTACLE: close, FREE_SPACE: free}


def _behaviour_masks(
    trace: BehaviourTrace, free: np.ndarray, params: AnalysisParams
) -> dict[str, np.ndarray]:
    v = np.array([abs(s.v) for s in trace.samples])
    w = np.array([abs(s.w) for s in trace.samples])
    possible = np.array([params.mode_max_speed.get(s.mode, np.nan) for s in trace.samples])
    turning = (v < params.turn_speed) & (w > params.turn_rate)
    stopping = (v < params.stop_speed) & ~turning
    low = (v < params.low_speed) & ~stopping & ~turning
    with np.errstate(invalid="ignore"):  # an unknown mode (NaN) says nothing about what is possible
        # the target speed, not the surroundings, holds the robot back (R-4 raises it)
        held = (
            (v >= params.slower_fraction * possible) & (v <= 1.05 * possible) & (possible < params.free_speed)
        )
        slower = (v >= params.low_speed) & held & free
    return {LOW_T_VEL: low, STOPPING: stopping, TURNING_IN_PLACE: turning, SLOWER_THAN_POSSIBLE: slower}


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """The maximal [start, end) index runs where `mask` holds."""
    edges = np.diff(np.concatenate(([0], mask.astype(np.int8), [0])))
    return [(int(a), int(b)) for a, b in zip(np.flatnonzero(edges == 1), np.flatnonzero(edges == -1))]


def _duration(trace: BehaviourTrace, start: int, end: int) -> float:
    """Sim s covered by samples [start, end): each lasts until the next sample."""
    s = trace.samples
    return s[min(end, len(s) - 1)].t - s[start].t


def _severity(trace: BehaviourTrace, feature: str, start: int, end: int, params: AnalysisParams) -> float:
    duration = _duration(trace, start, end)
    if feature in (STOPPING, TURNING_IN_PLACE):
        return duration
    length = trace.length(start, min(end + 1, len(trace.samples)))
    speed = params.free_speed if feature == SLOWER_THAN_POSSIBLE else params.reference_speed
    return max(0.0, duration - length / speed)
