"""The declarative bus-key → fluent table."""

import math

import pytest

from src_agent.rpl import FluentEntry, FluentRegistry, FluentTable, Interpreter, prim, ref, seq, wait_for


def table(fluents):
    return FluentTable.from_rows(
        [
            ("rhino/localization/pose", "x", "ROBOT-X"),
            ("rhino/localization/pose", "y", "ROBOT-Y"),
            ("rhino/localization/pose", "theta", "ROBOT-O", "rad2deg"),
            ("rhino/localization/quality", "accuracy", "POS-ACCURACY"),
            ("rhino/localization/quality", "@ambiguity", "POS-AMBIGUITY"),
            ("rhino/door_estimator/door/*", "angle", "DOOR-{0}-ANGLE"),
            ("rhino/*/status", "state.name", "MODULE-{0}-STATE"),
            ("rhino/email_server/inbox", None, "LAST-EMAIL"),
            FluentEntry("rhino/email_server/inbox", None, "NEW-EMAIL?", "true", pulse=True),
        ],
        fluents,
        extractors={"@ambiguity": lambda m: len(m["maxima"])},
    )


def test_entries_update_fluents():
    fluents = FluentRegistry()
    t = table(fluents)
    assert t.apply("rhino/localization/pose", {"x": 1.5, "y": 9.0, "theta": math.pi}) == 3
    assert fluents["ROBOT-X"].value == 1.5 and fluents["ROBOT-O"].value == pytest.approx(180.0)
    t.apply("rhino/localization/quality", {"accuracy": 0.3, "maxima": [1, 2, 3]})
    assert fluents["POS-ACCURACY"].value == 0.3 and fluents["POS-AMBIGUITY"].value == 3
    t.apply("rhino/door_estimator/door/A-120", {"angle": 0.4})
    t.apply("rhino/colli/status", {"state": {"name": "running"}})
    assert fluents["DOOR-A-120-ANGLE"].value == 0.4 and fluents["MODULE-colli-STATE"].value == "running"
    assert t.apply("rhino/unknown/topic", {"x": 1}) == 0
    assert "rhino/door_estimator/door/*" in t.keys()


def test_bad_messages_are_counted_and_dropped():
    fluents = FluentRegistry()
    t = table(fluents)
    t.apply("rhino/localization/pose", {"x": 1.0})  # y and theta missing
    t.apply("rhino/localization/pose", {"x": 2.0, "y": 1.0, "theta": "north"})
    assert fluents["ROBOT-X"].value == 2.0 and fluents["ROBOT-Y"].value == 1.0
    assert sum(t.dropped.values()) == 3
    with pytest.raises(ValueError):
        FluentTable.from_rows([("k", "f", "F", "no-such-transform")], fluents)


def test_pulsed_entries_wake_plans_through_the_interpreter():
    ip = Interpreter()
    t = table(ip.fluents)
    got = []
    ip.register_primitive("READ", lambda ctx: got.append(ctx.fluent("LAST-EMAIL").value))
    ip.fluent("NEW-EMAIL?", False)
    task = ip.spawn(seq(wait_for(ref("NEW-EMAIL?")), prim("READ")))
    ip.run_for(1)
    ip.post(t.apply, "rhino/email_server/inbox", {"from": "peters2", "subject": "Library book"})
    ip.run_until_complete(task)
    assert got == [{"from": "peters2", "subject": "Library book"}]
    assert ip.fluents["NEW-EMAIL?"].value is False  # a pulse, reset after its cycle
