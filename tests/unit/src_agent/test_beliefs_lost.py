"""LOST? (book §3.1.1): several maxima or a wide one — unless the localization says it still
trusts the belief (a belief that widened among visitors while the robot stood still)."""

from __future__ import annotations

from maps.satd import SatdMap
from src_agent import beliefs
from src_agent.knowledge import MapKnowledge
from src_agent.rpl import Interpreter, VirtualClock


def test_lost_is_the_beliefs_shape_unless_the_localization_still_trusts_it() -> None:
    ip = Interpreter(VirtualClock(), seed=0)
    keep = beliefs.install(ip, MapKnowledge(SatdMap.load("museum").to_dict()))
    f = ip.fluents
    f["POS-ACCURACY"].set(0.1)
    assert f["LOST?"].value is False
    f["POS-AMBIGUITY"].set(2)
    assert f["LOST?"].value is True  # no verdict of the localization: the shape decides (courier, models)
    f["POS-LOCALIZED"].set(True)
    assert f["LOST?"].value is False  # the localization kept its trust: the robot stood still
    f["POS-LOCALIZED"].set(False)
    assert f["LOST?"].value is True
    f["POS-AMBIGUITY"].set(1)
    assert f["LOST?"].value is False  # narrow, not yet retested: not lost
    assert keep
