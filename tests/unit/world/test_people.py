"""People hear the robot, load and unload items, press buttons — when they are there."""

from __future__ import annotations

from tests.unit.world.driving import drive_to, settle

ITEMS = """
items:
  - {id: red-letter, kind: letter, color: red, at: michael-desk}
  - {id: blue-book, kind: book, color: blue, at: jan-desk}
"""
LOAD = {"act": "load", "item": "red-letter"}


def test_loading_a_letter_moves_it_into_the_robot_and_presses_its_colour(make_world):
    w = make_world("name: t\nrobot: {at: michael-desk}\n" + ITEMS)
    heard_by = w.say("Please put the red letter into my box.", LOAD)
    assert set(heard_by) == {"michael", "dieter"}  # both sit in A-120
    settle(w, 4.5)
    assert w.items()["red-letter"] == "michael-desk" and not w.button_events()  # 5 s response time
    settle(w, 1.0)
    assert w.items()["red-letter"] == "robot"
    presses = w.button_events()
    assert [c for _, c in presses] == ["red"] and abs(presses[0][0] - 5.0) < 0.02
    assert w.button_events() == []  # drained
    kinds = [e["kind"] for e in w.drain_world_events()]
    assert kinds.count("heard") == 2 and "item-moved" in kinds and "button" in kinds
    assert w.truth()["items"] == {"red-letter": "robot", "blue-book": "jan-desk"}


def test_an_absent_person_does_not_load(make_world):
    people = "people:\n  - {name: michael, present: false}\n  - {name: dieter, away: [['11:30', '12:30']]}\n"
    w = make_world("name: t\nrobot: {at: michael-desk}\n" + people + ITEMS)
    assert w.say("Please load the red letter.", LOAD) == []
    settle(w, 10.0)
    assert w.items()["red-letter"] == "michael-desk"
    assert w.button_events() == [] and w.heard == []


def test_nobody_answers_when_the_robot_left(make_world):
    w = make_world("name: t\nrobot: {at: michael-desk}\n" + ITEMS)
    assert w.say("Please load the red letter.", LOAD)
    drive_to(w, 10.6, 7.0, timeout=20.0)  # out of reach before the 5 s are up
    settle(w, 5.0)
    assert w.items()["red-letter"] == "michael-desk" and w.button_events() == []


def test_unloading_puts_the_item_on_the_furniture(make_world):
    items = "items:\n  - {id: green-book, kind: book, color: green, at: robot}\n"
    people = "people:\n  - {name: jan, response: 2}\n"
    w = make_world("name: t\nrobot: {at: jan-desk}\n" + people + items)
    assert w.say(
        "Please take the green book.", {"act": "unload", "item": "green-book", "to": "jan-desk"}
    ) == ["jan"]
    settle(w, 2.5)
    assert w.items()["green-book"] == "jan-desk"
    assert [c for _, c in w.button_events()] == ["green"]


def test_a_visitor_at_nobodys_desk_hears_and_loads(make_world):
    text = (
        "name: t\nrobot: {at: nobody-desk}\npeople:\n  - {name: guest, desk: nobody-desk, response: 1}\n"
        "items:\n  - {id: y, kind: letter, color: yellow, at: nobody-desk}\n"
    )
    w = make_world(text)
    assert w.say("hello", {"act": "load", "item": "y"}) == ["guest"]
    settle(w, 1.5)
    assert w.items()["y"] == "robot" and [c for _, c in w.button_events()] == ["yellow"]


def test_hearing_in_the_hallway_reaches_four_metres(make_world, satd):
    lx, ly = make_world().present_people()["librarian"]  # in A-110, 3.7 m north of the hallway edge
    near = make_world(f"name: t\nrobot: {{pose: [{lx}, 12.7, 90]}}\n")
    far = make_world(f"name: t\nrobot: {{pose: [{lx}, 9.0, 90]}}\n")
    assert satd.room_of(lx, 12.7) == satd.room_of(lx, 9.0) == "hallway"
    assert ly - 12.7 < 4.0 < ly - 9.0
    assert "librarian" in near.say("hello") and "librarian" not in far.say("hello")
    inside = make_world("name: t\nrobot: {at: library-shelf-1}\n")
    assert inside.say("hello") == ["librarian"]
