"""The tour guide on a virtual clock (book §6.2): the plans the src_agent process runs in the guide
role, against simple models of the museum (`models.py`) instead of the bus."""

from __future__ import annotations

import math

import pytest

from tests.unit.guide.models import KM, Museum

BUDGET = 360.0


def museum(tmp_path, **kw) -> Museum:
    m = Museum(tmp_path / "travel-times.sqlite", **kw).start()
    m.ip.run_until(1.0)  # parked at the central area
    return m


def near(m: Museum, place: str, tol: float = 0.05) -> bool:
    p = KM.place(place)
    x, y = m.robot()
    return math.hypot(x - p.x, y - p.y) < tol


def presented(m: Museum) -> list[str]:
    return [e["exhibit"] for e in m.kinds("presented")]


def test_a_tour_presents_its_exhibits_in_order_and_learns_the_travel_times(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.request_tour()
    tour = m.run_until_ended(tid)
    composed = m.kinds("tour-composed")[0]["exhibits"]
    assert tour["ended"] == "completed" and len(composed) >= 3
    assert tour["exhibits"] == composed == presented(m) == m.presentations() == m.announcements()
    # every move from one exhibit to the next is an example: recorded, the pair's MLE updated;
    # so are the legs from the central area, where the tour starts, and back there at its end
    trips = [(e["from"], e["to"]) for e in m.kinds("travel-time")]
    legs = ["central-area", *composed, "central-area"]
    assert trips == list(zip(legs, legs[1:]))
    assert m.times.examples() == len(trips)
    for e in m.kinds("travel-time"):
        est = m.times.estimate(e["from"], e["to"])
        assert (est.n, est.prior) == (1, False) and est.mean == pytest.approx(e["seconds"], abs=0.05)
    # a second tour over the same pair updates the mean (Welford's running MLE)
    m.times.record(composed[0], composed[1], 2 * m.times.estimate(composed[0], composed[1]).mean)
    assert m.times.estimate(composed[0], composed[1]).n == 2


def test_the_tour_lasts_its_budget_with_the_prior_travel_times_and_ends_at_the_central_area(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.request_tour()
    tour = m.run_until_ended(tid)
    assert abs(tour["duration"] - BUDGET) <= 0.1 * BUDGET
    adaptations = m.kinds("plan-adaptation")
    assert len(adaptations) == len(tour["exhibits"])  # after each presentation
    assert adaptations[-1]["end"] and adaptations[-1]["rest"] == []  # should_end: back to the centre
    ended = m.kinds("tour-ended")[0]
    assert ended["ended"] == "completed" and near(m, "central-area") and m.guide.parked


@pytest.mark.parametrize("crowd", [0.6, 1.5, 2.0])
def test_the_composition_adaptor_revises_the_rest_of_the_tour_to_keep_its_budget(tmp_path, crowd):
    """Visitors make every trip `crowd` times as long as the prior says: after each presentation
    the rest of the tour is composed anew, so the tour still lands within 10 % of its budget —
    the static tour (composed once, at its start) does not."""
    adaptive = museum(tmp_path / "a", adaptive=True)
    adaptive.goto.factor = lambda _place: crowd
    tour = adaptive.run_until_ended(adaptive.guide.request_tour())
    revised = [e for e in adaptive.kinds("plan-adaptation") if e["revised"]]
    assert revised and abs(tour["duration"] - BUDGET) <= 0.1 * BUDGET
    assert (
        adaptive.announcements() == adaptive.presentations() == tour["exhibits"]
    )  # none replaced on the way
    # the plan as it ended is the tour as it was given: what it presented, nothing more to do
    assert tour["planned"] == tour["exhibits"] and adaptive.kinds("plan-adaptation")[-1]["rest"] == []
    static = museum(tmp_path / "s", adaptive=False)
    static.goto.factor = lambda _place: crowd
    baseline = static.run_until_ended(static.guide.request_tour())
    assert not static.kinds("plan-adaptation")
    assert abs(baseline["duration"] - BUDGET) > 0.1 * BUDGET


def test_a_presentation_cut_mid_talk_by_relocalization_starts_again_and_presents_each_exhibit_once(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.request_tour()
    m.ip.run_until(70.0)  # the first exhibit's talk started at 54.4 (45 s long)
    first = m.kinds("presentation-start")[0]["exhibit"]
    m.ip.fluents["POS-AMBIGUITY"].set(2)  # lost: the stabilizer takes the wheels a second later
    tour = m.run_until_ended(tid)
    assert m.localize.calls == 1
    assert [e["reason"] for e in m.kinds("tour-interrupted")] == ["lost"]
    talks = [e for e in m.kinds("presentation-start") if e["exhibit"] == first]
    assert len(talks) == 2 and talks[1]["t"] > m.kinds("relocalize-end")[0]["t"]  # from its beginning
    assert presented(m) == tour["exhibits"] and len(set(presented(m))) == len(presented(m))
    assert m.announcements().count(first) == 1  # resumed, not announced again
    assert tour["ended"] == "completed"


def test_a_presentation_cut_mid_drive_resumes_driving_and_does_not_learn_the_interrupted_trip(tmp_path):
    m = museum(tmp_path)
    m.goto.speed = 0.2  # long trips
    tid = m.guide.request_tour()
    while not m.kinds("presented"):
        m.ip.run_until(m.ip.now + 1.0)
    m.ip.run_until(m.ip.now + 5.0)  # on the way to the second exhibit
    second = m.guide.current.planned[1]
    trips = [(e["from"], e["to"]) for e in m.kinds("travel-time")]
    assert m.guide.current.planned[:1] == presented(m) and trips == [("central-area", presented(m)[0])]
    assert m.goto.log[-1][1:] == ("start", second)
    m.ip.fluents["POS-AMBIGUITY"].set(2)
    m.ip.call_later(0.5, m.ip.fluents["POS-AMBIGUITY"].set, 1)  # a flicker: not lost
    m.ip.run_until(m.ip.now + 3.0)
    assert not m.kinds("relocalize-start")
    m.ip.fluents["POS-AMBIGUITY"].set(2)  # lost for good: relocalize
    tour = m.run_until_ended(tid)
    assert len(m.kinds("relocalize-start")) == 1
    learned = [(e["from"], e["to"]) for e in m.kinds("travel-time")]
    assert (presented(m)[0], second) not in learned  # the trip the stabilizer cut is no example
    assert presented(m) == tour["exhibits"] and len(set(presented(m))) == len(presented(m))
    assert m.announcements() == presented(m)  # each announced once, also the one resumed
    assert m.presentations() == presented(m)  # no talk was cut: none said twice


def test_a_robot_that_stays_lost_ends_the_tour(tmp_path):
    m = museum(tmp_path)
    m.localize.fails = True
    tid = m.guide.request_tour()
    m.ip.run_until(30.0)  # on the way to the first exhibit
    m.ip.fluents["POS-AMBIGUITY"].set(2)
    m.ip.run_until(60.0)
    tour = m.guide.tour(tid)
    assert tour["ended"] == "lost" and tour["exhibits"] == [] and m.localize.calls == 1
    assert m.speech.said[-1][2] == {"act": "tour-interrupted", "reason": "lost"}


def test_battery_low_ends_the_tour_politely_and_the_robot_recharges_at_the_charger(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.request_tour()
    m.ip.call_at(120.0, m.ip.fluents["BATTERY-LEVEL"].set, 0.1)  # during the second talk
    m.ip.run_until(121.0)
    tour = m.guide.tour(tid)
    assert tour["ended"] == "battery" and tour["duration"] == pytest.approx(119.0)
    assert len(tour["exhibits"]) == 1  # the talk under way was cut: not presented
    assert m.speech.said[-1][2] == {"act": "tour-end", "reason": "battery"}
    while not m.kinds("battery-full"):
        m.ip.run_until(m.ip.now + 5.0)
    full = m.kinds("battery-full")[0]["t"]
    at_charger = [t for t, what, place in m.goto.log if (what, place) == ("arrived", "charger")]
    assert at_charger and at_charger[0] < full  # it waited at the charger until the battery was full
    assert all(t >= full for t, what, _ in m.goto.log if what == "start" and t > at_charger[0])
    while not m.guide.parked:
        m.ip.run_until(m.ip.now + 5.0)
    assert near(m, "central-area")  # back where tours start
    # the next tour starts from there and presents again what the cut one had planned
    tid2 = m.guide.request_tour()
    assert m.run_until_ended(tid2)["ended"] == "completed"
    assert [t["ended"] for t in m.guide.tours()] == ["battery", "completed"]


def test_battery_low_while_parked_recharges_without_a_word(tmp_path):
    m = museum(tmp_path)
    m.ip.fluents["BATTERY-LEVEL"].set(0.1)
    m.ip.run_until(400.0)
    assert m.kinds("battery-full") and not m.speech.said and m.guide.parked and near(m, "central-area")
    assert m.guide.tours() == []


def test_a_static_tour_presents_its_fixed_exhibits_without_the_adaptor(tmp_path):
    m = museum(tmp_path)
    fixed = ["corliss-engine", "watt-engine", "newcomen-engine"]
    tid = m.guide.request_tour(exhibits=fixed)
    tour = m.run_until_ended(tid)
    assert tour["exhibits"] == fixed and tour["static"] and tour["ended"] == "completed"
    assert not m.kinds("plan-adaptation")


def test_a_place_found_unreachable_makes_the_guide_relocalize_once_and_go_on(tmp_path):
    """In the museum every place is reachable: the planner's "unreachable" means a wrong belief
    (a relocalization among visitors that converged on the wrong pose). The guide relocalizes
    and drives on, instead of retrying the unreachable goal for ever."""
    m = museum(tmp_path)
    m.goto.unreachable.add("central-area")  # from where the robot wrongly believes it is
    m.localize.on_found.append(m.goto.unreachable.clear)
    tid = m.guide.request_tour(exhibits=["corliss-engine", "watt-engine"])
    tour = m.run_until_ended(tid)
    assert tour["ended"] == "completed" and near(m, "central-area")
    assert m.localize.calls == 1
    (start,) = [e for e in m.kinds("relocalize-start") if e.get("reason") == "unreachable"]
    assert start["place"] == "central-area" and m.kinds("relocalize-end")


def test_a_rehearsal_drives_its_tour_without_the_talks_and_learns_every_leg(tmp_path):
    """The training day of bench/tours.py: each exhibit named, none talked about, every trip of
    the walk (from the central area, between exhibits, back) an example of the table."""
    m = museum(tmp_path)
    fixed = ["corliss-engine", "watt-engine", "newcomen-engine"]
    talks = sum(m.guide.exhibits[e].talk_s for e in fixed)
    full = m.run_until_ended(m.guide.request_tour(exhibits=fixed))
    rehearsed = m.run_until_ended(m.guide.request_tour(exhibits=fixed, rehearsal=True))
    assert rehearsed["exhibits"] == fixed and rehearsed["rehearsal"] and rehearsed["ended"] == "completed"
    assert rehearsed["duration"] < full["duration"] - 0.8 * talks  # the talks are left out
    legs = ["central-area", *fixed, "central-area"]
    trips = [(e["from"], e["to"]) for e in m.kinds("travel-time")]
    assert trips == 2 * list(zip(legs, legs[1:]))
    with pytest.raises(ValueError, match="rehearsal must be true or false"):
        m.guide.request_tour(rehearsal="yes")


def test_tours_run_one_at_a_time_in_the_order_asked(tmp_path):
    m = museum(tmp_path)
    first = m.guide.request_tour(topic="computing", budget_s=240)
    second = m.guide.request_tour(topic="transport", budget_s=240)
    m.run_until_ended(second, limit=2000.0)
    t1, t2 = m.guide.tours()
    assert t1["ended"] == t2["ended"] == "completed"
    assert t1["started"] + t1["duration"] <= t2["started"]
    assert set(t1["exhibits"]) <= {"hollerith-tabulator", "eniac-panel", "transistor", "apple-ii"}
    assert set(t2["exhibits"]) <= {"john-bull-locomotive", "model-t", "bicycle", "wright-engine"}
    assert first != second and all(t["exhibits"] for t in (t1, t2))


def test_a_cancelled_tour_ends_and_the_robot_parks(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.request_tour()
    waiting = m.guide.request_tour()
    assert m.guide.cancel_tour(waiting)["ended"] == "cancelled"
    m.ip.run_until(80.0)
    m.guide.cancel_tour(tid)
    tour = m.run_until_ended(tid)
    assert tour["ended"] == "cancelled" and near(m, "central-area")
    assert [t["status"] for t in m.guide.tours()] == ["ended", "ended"] and m.guide.idle()


def test_a_doorway_that_always_stands_open_is_never_believed_closed(tmp_path):
    """Visitors in the east gallery's doorway once made the door estimator read it closed, and
    the guide skipped the exhibits behind it; the map says the doorway always stands open."""
    m = museum(tmp_path)
    m.guide.door_seen("east-gallery", "closed")
    assert [(e["door"], e["state"]) for e in m.kinds("door-misread")] == [("east-gallery", "closed")]
    assert m.guide.door_beliefs() == {}
    m.guide.door_seen("east-gallery", "ajar")  # what is not "closed" is taken as it is
    assert m.guide.door_beliefs() == {"east-gallery": {"state": "ajar"}}
    behind = [e for e, x in m.guide.exhibits.items() if m.guide.km.room_of_place(e) == "east-gallery"][:2]
    m.guide.door_seen("east-gallery", "closed")
    tour = m.run_until_ended(m.guide.request_tour(exhibits=behind))
    assert tour["exhibits"] == behind and not tour["skipped"]
