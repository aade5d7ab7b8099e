"""The tour guide's plans as data (book §6.2.1): printed so that the book's listing is recognisable,
and referring only to names the guide defines."""

from __future__ import annotations

from src_agent.plans.guide_top_level import tour_guide
from src_agent.plans.top_level import stabilizers
from src_agent.plans.tour import achieve_presented, tour_plan
from src_agent.rpl import find, find_named, format_plan
from tests.unit.guide.models import SATD, Museum

WATT = SATD.exhibits["watt-engine"]


def test_achieve_presented_prints_like_the_books_listing():
    text = format_plan(achieve_presented(WATT))
    # IF EXECUTION-STATE(EXH, TO-BE-PRESENTED) THEN WITH VALVE WHEELS ...
    assert text.startswith("(if (= (execution-state watt-engine) to-be-presented)")
    assert "(with-valve WHEELS" in text
    # ... DO IN PARALLEL ANNOUNCE-EXHIBIT(EXH), ACHIEVE(LOC(RHINO, EXH-LOC)) ...
    par_at = text.index("(par")
    assert (
        par_at
        < text.index("(named-subplan ANNOUNCE-EXHIBIT")
        < text.index("(achieve (LOC ROBOT watt-engine))")
    )
    # ... then FACE-EXHIBIT(EXH), GIVE-PRESENTATION(EXH), sequentially
    assert text.index("(named-subplan GO-TO-EXHIBIT") < text.index("(named-subplan FACE-EXHIBIT")
    assert text.index("(named-subplan FACE-EXHIBIT") < text.index("(named-subplan GIVE-PRESENTATION")
    assert "(wait-time 90.0)" in text  # the talk lasts the exhibit's known duration
    assert ":interrupted presentation-interrupted?" in text  # restartable after a stabilizer


def test_the_tour_plan_is_a_sequence_of_achieve_presented_under_the_composition_adaptor():
    text = format_plan(tour_plan("tour-1", ["watt-engine", "newcomen-engine"]))
    assert "(with-plan-adaptor TOUR-COMPOSITION PRESENTATION-DONE?" in text
    assert ":tactical (COMPOSE-REST-OF-TOUR)" in text
    assert text.index("(achieve (PRESENTED watt-engine))") < text.index(
        "(achieve (PRESENTED newcomen-engine))"
    )
    assert "(at-location central-area (TOUR-ENDED tour-1 :completed))" in text
    static = format_plan(tour_plan("tour-2", ["watt-engine"], adaptive=False))
    assert "with-plan-adaptor" not in static and "(achieve (PRESENTED watt-engine))" in static


def test_the_running_guide_prints_its_tour(tmp_path):
    m = Museum(tmp_path / "tt.sqlite").start()
    m.ip.run_until(1.0)
    m.guide.request_tour()
    m.ip.run_until(30.0)
    text = m.guide.plan_text()
    assert "(named-subplan CURRENT-TOUR" in text and "(named-subplan TOUR-tour-1" in text
    assert "(achieve (PRESENTED steam-turbine))" in text
    assert "(swap-plan (NEXT-TOUR) CURRENT-TOUR)" in text


def test_the_plans_refer_only_to_names_the_guide_defines(tmp_path):
    """Reductions are not checked at spawn time: every presentation plan is checked here."""
    m = Museum(tmp_path / "tt.sqlite")
    for exhibit in SATD.exhibits.values():
        m.ip.check_plan(achieve_presented(exhibit))
    m.ip.check_plan(tour_plan("tour-1", list(SATD.exhibits)))
    m.ip.check_plan(tour_guide())


def test_the_courier_keeps_its_stabilizers():
    plan = stabilizers()
    assert find(plan, kind="at-location")[0].node.args == ("parking",)
    assert "TOUR-INTERRUPTED" not in format_plan(plan)
    guide = tour_guide()
    assert find_named(guide, "PARK") is not None and "(at-location charger" in format_plan(guide)
