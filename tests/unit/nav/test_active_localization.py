"""Active localization: the chosen move tells look-alike hypotheses apart; stop criterion and step bound."""

from __future__ import annotations

import math

import numpy as np

from maps.satd import SatdMap
from modules.active_localization.strategy import ActiveLocalizer, ActiveParams, PoseHypothesis, from_clusters
from modules.localization.mcl import Mcl

from . import synth

TRUE = (14.7, 10.635, 0.0)
TURNED = (
    14.7,
    10.635,
    math.pi,
)  # with all doors closed the hallway looks the same turned by 180 degrees here


def closed(satd: SatdMap) -> dict[str, float]:
    return {n: 0.0 for n in satd.doors}


def test_chosen_move_resolves_a_two_hypothesis_belief(satd: SatdMap) -> None:
    rng = np.random.default_rng(4)
    doors = closed(satd)
    segs = synth.segments(satd, doors)
    mcl = Mcl.from_map(satd, seed=4)
    mcl.init_hypotheses([(*TRUE, 0.5), (*TURNED, 0.5)], sigma=(0.05, math.radians(2.0)))
    for _ in range(5):  # standing still does not help
        mcl.update_scan(*synth.scan(segs, TRUE, rng))
    e = mcl.estimate()
    assert e.ambiguity == 2
    al = ActiveLocalizer(satd)
    al.set_door_angles(doors)
    decision = al.next_move(from_clusters(e.hypotheses), e.ambiguity, e.accuracy)
    assert decision.reason == "move" and decision.move is not None
    print(
        f"move {[(round(math.degrees(t)), d) for t, d in decision.move.legs]}: "
        f"entropy {decision.entropy:.2f} -> expected {decision.move.expected_entropy:.3f} nats"
    )
    assert decision.move.expected_entropy < 0.2 * decision.entropy
    pose = synth.execute_legs(mcl, TRUE, decision.move.legs, segs, rng)
    e = mcl.estimate()
    assert e.ambiguity == 1
    assert math.hypot(e.x - pose[0], e.y - pose[1]) < 0.1 and synth.angle_diff(
        e.theta, pose[2]
    ) < math.radians(2.0)
    assert al.next_move(from_clusters(e.hypotheses), e.ambiguity, e.accuracy).reason == "localized"


def test_moves_are_safe_under_every_hypothesis(satd: SatdMap) -> None:
    al = ActiveLocalizer(satd)
    al.set_door_angles(closed(satd))
    hyps = [PoseHypothesis(*TRUE, 0.5), PoseHypothesis(*TURNED, 0.5)]
    move = al.choose(hyps)
    assert move is not None
    for h in hyps:
        path = [(h.x, h.y)] + [(x, y) for x, y, _ in move.poses((h.x, h.y, h.theta))]
        for (x0, y0), (x1, y1) in zip(path[:-1], path[1:]):
            for s in np.linspace(0.0, 1.0, 30):
                region = satd.region_at(x0 + s * (x1 - x0), y0 + s * (y1 - y0))
                assert (
                    region is not None and region.kind != "doorway"
                )  # doors are closed: stays in the hallway


def test_stop_criterion_and_step_bound(satd: SatdMap) -> None:
    al = ActiveLocalizer(satd, ActiveParams(max_steps=2))
    hyps = [PoseHypothesis(*TRUE, 0.5), PoseHypothesis(*TURNED, 0.5)]
    assert al.next_move(hyps[:1], ambiguity=1, accuracy=0.2).reason == "localized"
    assert al.next_move(hyps, ambiguity=2, accuracy=0.2).reason == "move"
    assert al.next_move(hyps, ambiguity=2, accuracy=0.2).reason == "move"
    assert al.next_move(hyps, ambiguity=2, accuracy=0.2).reason == "max-steps"
    al.reset()
    assert al.next_move(hyps, ambiguity=2, accuracy=0.2).reason == "move"


def test_no_move_when_nothing_can_be_learnt(satd: SatdMap) -> None:
    """A single wide maximum: no hypothesis to tell apart, yet not accurate: say so rather than wander."""
    al = ActiveLocalizer(satd)
    decision = al.next_move([PoseHypothesis(*TRUE, 1.0)], ambiguity=1, accuracy=0.9)
    assert decision.move is None and decision.reason == "no-informative-move"
