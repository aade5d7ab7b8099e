"""The courier's search for a letter (book §6.4.3) without processes: the order of places the
hints give, and SEARCH-FOR run on the virtual clock against the projector's models of driving,
doors and people, with the camera's letter verdicts simulated per desk (as test_vision does)."""

from __future__ import annotations

import pytest

from src_agent.courier import Courier
from src_agent.journal import MemoryJournal
from src_agent.knowledge import MapKnowledge
from src_agent.projection.models import ProjectedWorld, install
from src_agent.rpl import Interpreter, SimulatedProcessModule, VirtualClock
from src_agent.search.places import PlaceSearch

KM = MapKnowledge.from_map_file()
BOOK_HINTS = [  # "probably in A-120, next to Michael's desk, or in A-111" (the language server's job)
    {"room": "A-120", "relation": "next-to", "landmark": "michael-desk", "p": 0.6},
    {"room": "A-111", "relation": "in", "landmark": None, "p": 0.32},
]
START = (24.0, 6.0)


@pytest.fixture(scope="module")
def searcher() -> PlaceSearch:
    s = PlaceSearch(KM)
    s.warm()
    return s


def test_the_hints_order_the_places_most_likely_first(searcher):
    assert searcher.order(BOOK_HINTS, START, frozenset()) == ["michael-desk", "meeting-table", "wolfram-desk"]
    shares = searcher.shares(BOOK_HINTS)
    assert shares["michael-desk"] > 0.7 and shares["meeting-table"] > shares["wolfram-desk"] > 0.0


def test_a_closed_room_is_left_out_and_the_rest_ordered_anew(searcher):
    """Fig. 6.15: without A-120 the mass of A-111 leads, and the next room's desk makes up the cover."""
    assert searcher.order(BOOK_HINTS, START, frozenset({"A-120"})) == [
        "meeting-table",
        "wolfram-desk",
        "hanno-desk",
    ]


def test_where_the_robot_is_changes_the_order_of_equally_likely_places(searcher):
    even = [
        {"room": "A-111", "relation": "in", "landmark": None, "p": 0.5},
        {"room": "A-113", "relation": "in", "landmark": None, "p": 0.5},
    ]
    near_jan, near_wolfram = KM.place("jan-desk"), KM.place("wolfram-desk")
    assert searcher.order(even, (near_jan.x, near_jan.y), frozenset())[0] == "jan-desk"
    assert KM.room_of_place(searcher.order(even, (near_wolfram.x, near_wolfram.y), frozenset())[0]) == "A-111"


@pytest.mark.parametrize(
    "hints, reason",
    [
        ([{"room": "A-999", "relation": "in", "landmark": None, "p": 0.5}], "A-999"),
        (
            [
                {"room": "A-120", "relation": "in", "landmark": None, "p": 0.8},
                {"room": "A-111", "relation": "in", "landmark": None, "p": 0.5},
            ],
            "contradictory",
        ),
    ],
)
def test_bad_hints_are_refused_with_the_reason(searcher, hints, reason):
    with pytest.raises(ValueError, match=reason):
        searcher.order(hints, START, frozenset())


def courier_in(doors_closed: set[str], letter_at: str | None, searcher: PlaceSearch):
    """A courier on the virtual clock in the projector's world; the camera sees the red letter
    only on `letter_at` (the verdicts CHECK-LETTER-COLOUR gets from Recipe)."""
    ip = Interpreter(VirtualClock(), seed=0)
    events: list[dict] = []
    courier = Courier(
        ip,
        KM,
        lambda kind, **data: events.append({"t": ip.now, "kind": kind, **data}),
        journal=MemoryJournal(),
        searcher=searcher,
    )
    world = ProjectedWorld(
        doors={r: "closed" if r in doors_closed else "open" for r in KM.doors},
        items={"red-letter": letter_at} if letter_at else {},
        colours={"red-letter": "red"},
        letters={"red-letter"},
    )
    world.on_door_seen.append(courier.door_seen)
    install(ip, KM, world)
    looks: list[str] = []

    def verdict(a):
        looks.append(a.params["desk"])
        a.params["verdict-out"].set("expected" if a.params["desk"] == letter_at else "none")

    for name, effect in (
        ("GRAB-IMAGE", lambda a: a.params["grabbed-image"].set(4)),
        ("PROCESS-IMAGE", verdict),
    ):
        ip.register_process_module(SimulatedProcessModule(name, 0.5, effect=effect))
    for name in ("LOAD-RECIPE-MODULE", "POINT-CAMERA"):
        ip.register_process_module(SimulatedProcessModule(name, 0.05))
    ip.fluents["ROBOT-X"].set(START[0])
    ip.fluents["ROBOT-Y"].set(START[1])
    courier.start()
    return ip, courier, world, events, looks


def kinds(events, *wanted):
    return [e["kind"] for e in events if e["kind"] in wanted]


def test_a_closed_door_replans_the_search_and_the_found_letter_is_delivered(searcher):
    ip, courier, world, events, looks = courier_in({"A-120"}, "wolfram-desk", searcher)
    r = courier.add_request(
        {"item": "red-letter", "kind": "letter", "colour": "red", "to": "hanno-desk", "hints": BOOK_HINTS}
    )
    assert r.search == ["michael-desk", "meeting-table", "wolfram-desk"]  # A-120 not yet seen closed
    ip.run_until(600.0)
    (replanned,) = [e for e in events if e["kind"] == "search-replanned"]
    assert replanned["without"] == "A-120" and replanned["order"][:2] == ["meeting-table", "wolfram-desk"]
    assert looks == ["meeting-table", "wolfram-desk"]  # never at Michael's desk: its door is closed
    (found,) = [e for e in events if e["kind"] == "found"]
    assert found["place"] == "wolfram-desk" and found["searched"] == looks
    r = courier.requests[r.id]
    assert (r.status, r.at, world.items["red-letter"]) == ("delivered", "wolfram-desk", "hanno-desk")


def test_a_letter_nowhere_fails_saying_where_the_robot_looked(searcher):
    ip, courier, world, events, looks = courier_in(set(), None, searcher)
    r = courier.add_request(
        {"item": "red-letter", "kind": "letter", "colour": "red", "to": "hanno-desk", "hints": BOOK_HINTS}
    )
    ip.run_until(900.0)
    r = courier.requests[r.id]
    assert looks == ["michael-desk", "meeting-table", "wolfram-desk"]
    assert (r.status, r.reason) == (
        "failed",
        "not found (I looked at michael-desk, meeting-table, wolfram-desk)",
    )


def test_the_deadline_ends_a_search_and_reports_what_was_searched(searcher):
    ip, courier, world, events, looks = courier_in(set(), None, searcher)
    r = courier.add_request(
        {
            "item": "red-letter",
            "kind": "letter",
            "colour": "red",
            "to": "hanno-desk",
            "hints": BOOK_HINTS,
            "deadline": 90.0,  # Michael's desk is looked at by 61 s, the meeting table by 104 s
        }
    )
    ip.run_until(300.0)
    r = courier.requests[r.id]
    assert r.status == "failed" and r.reason.startswith(
        "not found before the deadline (I looked at michael-desk"
    )
    assert r.reason == "not found before the deadline (I looked at michael-desk)" and looks == r.searched


def test_only_letters_of_a_colour_can_be_searched_for(searcher):
    ip, courier, *_ = courier_in(set(), None, searcher)
    r = courier.add_request({"item": "green-book", "to": "jan-desk", "hints": BOOK_HINTS})
    assert (r.status, r.reason) == ("rejected", "the robot can search only for letters of a known colour")


def test_a_blocked_approach_is_replaced_by_an_alternative_viewpoint(searcher):
    """Fig. 6.14: somebody stands in front of Michael's desk (the goto there fails :blocked); the
    robot looks at the desk from beside it and finds the letter; every alternative blocked too
    would skip the desk."""
    ip, courier, world, events, looks = courier_in(set(), "michael-desk", searcher)
    reached: list[str] = []

    def arrive(a):
        p = KM.place(a.params["place"])
        reached.append(p.name)
        ip.fluents["ROBOT-X"].set(p.x)
        ip.fluents["ROBOT-Y"].set(p.y)

    ip.register_process_module(
        SimulatedProcessModule(
            "ROBOT-GOTO",
            5.0,
            failure=lambda params: ":blocked" if params["place"] == "michael-desk" else None,
            effect=arrive,
        )
    )
    r = courier.add_request(
        {"item": "red-letter", "kind": "letter", "colour": "red", "to": "hanno-desk", "hints": BOOK_HINTS}
    )
    assert r.views["michael-desk"] == ["michael-desk/view-left", "michael-desk/view-right"]
    ip.run_until(300.0)
    (blocked,) = [e for e in events if e["kind"] == "search-viewpoint-blocked"]
    assert (blocked["place"], blocked["viewpoint"]) == ("michael-desk", "michael-desk")
    assert reached[0] == "michael-desk/view-left" and looks == ["michael-desk"]
    assert courier.requests[r.id].at == "michael-desk"  # found there, whichever side it was seen from
