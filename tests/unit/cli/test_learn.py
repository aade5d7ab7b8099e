"""`rhino learn`'s refusals before it starts a system: places that are not places, a library
that cannot be read — said with what is wrong, exit 2, nothing started."""

from __future__ import annotations

import json

import pytest

from rhino_cli.main import main


def test_a_place_that_is_not_one_is_refused_with_the_list_of_places(
    capsys: pytest.CaptureFixture[str],
) -> None:
    assert main(["learn", "nav", "--from", "nowhere", "--to", "michael-desk"]) == 2
    err = capsys.readouterr().err
    assert "'nowhere' is not a place" in err and "michael-desk" in err and "nobody-desk" in err


def test_a_corrupt_plan_library_is_refused_with_its_path(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    bad = tmp_path / "nav-plans.json"
    bad.write_text(json.dumps({"plans": {"a->b": {"start": "a", "goal": "b", "subplans": [{"name": "X"}]}}}))
    assert main(["learn", "nav", "--from", "nobody-desk", "--to", "michael-desk", "--plans", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err
    assert main(["learn", "show", "--plans", str(bad)]) == 2
    assert str(bad) in capsys.readouterr().err


def test_show_prints_the_learned_plans_in_the_books_style(
    tmp_path, capsys: pytest.CaptureFixture[str]
) -> None:
    from src_agent.learning.srnp import PlanLibrary, Srnp, Subplan
    from src_agent.learning.trace import Region

    lib = PlanLibrary(tmp_path / "nav-plans.json")
    sp = Subplan(
        "TRAVERSE-FREE-SPACE", Region(11.6, 8.9, 19.0, 9.7), (), (("travel-mode", "hallway"),), "D-5", "R-4"
    )
    lib.put(Srnp("nobody-desk", "michael-desk").with_subplan(sp))
    lib.save()
    assert main(["learn", "show", "--plans", str(lib.path)]) == 0
    out = capsys.readouterr().out
    assert out.startswith(";; nobody-desk->michael-desk v1\n(NAVIGATE-TO michael-desk :FROM nobody-desk")
    assert "(PARAMETERIZATIONS (travel-mode ← hallway))" in out and "(RULE R-4)" in out
