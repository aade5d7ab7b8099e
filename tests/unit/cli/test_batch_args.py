"""The campaign's parsers and bookkeeping: seed lists, variants, results files, summaries."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rhino_cli.argtypes import seeds
from rhino_cli.batch import parse_variant
from rhino_cli.campaign import summary
from rhino_cli.campaign.executor import append, done_ids


def test_seed_lists():
    assert seeds("0-4") == [0, 1, 2, 3, 4]
    assert seeds("7") == [7]
    assert seeds("0,3,5-7,3") == [0, 3, 5, 6, 7]
    for bad in ("", "a", "5-2", "-1", "1-", "0-20000"):
        with pytest.raises(argparse.ArgumentTypeError):
            seeds(bad)


@given(st.text(max_size=30))
def test_seed_parser_never_fails_other_than_with_a_clear_error(text: str):
    try:
        out = seeds(text)
    except argparse.ArgumentTypeError as exc:
        assert str(exc)
    else:
        assert out == sorted(set(out)) and all(s >= 0 for s in out)


def test_variants_set_only_known_settings():
    assert parse_variant("fcfs:RHINO_SRC_ADAPTIVE=false") == ("fcfs", {"RHINO_SRC_ADAPTIVE": "false"})
    assert parse_variant("default") == ("default", {})
    for bad in ("", "x:PATH=/tmp", "x:RHINO_SRC_ADAPTIVE", "a b:RHINO_LOG_LEVEL=INFO"):
        with pytest.raises(ValueError):
            parse_variant(bad)


def test_results_file_survives_a_torn_last_line_and_a_run_counts_once(tmp_path: Path):
    out = tmp_path / "r.jsonl"
    run = {"id": "s/default/seed-0", "scenario": "s", "variant": "default", "ok": False, "error": "boom"}
    append(out, run)
    append(out, {**run, "ok": True, "error": None, "sim_time": 100.0, "requests": [{"status": "delivered"}]})
    with out.open("a") as fh:
        fh.write('{"id": "torn')  # a campaign killed while writing
    assert done_ids(out) == {"s/default/seed-0"}
    (g,) = summary.groups(summary.load(out))
    assert (g.runs, g.failed, g.delivered, g.requests, g.durations) == (1, 0, 1, 1, [100.0])


def test_summary_of_an_empty_or_missing_file_is_a_clear_error(tmp_path: Path):
    with pytest.raises(summary.ResultsError, match="no results"):
        (tmp_path / "e.jsonl").write_text("garbage\n")
        summary.load(tmp_path / "e.jsonl")
    with pytest.raises(summary.ResultsError, match="cannot read"):
        summary.load(tmp_path / "missing.jsonl")


def test_plot_writes_a_png(tmp_path: Path):
    runs = [
        {
            "id": f"s/{v}/seed-{i}",
            "scenario": "s",
            "variant": v,
            "ok": True,
            "sim_time": 100.0 + i,
            "requests": [{"status": "delivered"}],
            "robot": {"collisions": 0},
        }
        for v in ("src", "fcfs")
        for i in range(3)
    ]
    summary.plot(summary.groups(runs), tmp_path / "p.png")
    assert (tmp_path / "p.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert json.dumps(runs)  # plain data


def test_a_projected_run_plays_the_timed_events_and_reports_its_figures():
    from rhino_cli.campaign.runs import RunSpec, run_one
    from rhino_cli.paths import ROOT

    text = (ROOT / "scenarios" / "fig-1-3-b.yaml").read_text()
    res = run_one(RunSpec(scenario="fig-1-3-b", text=text, seed=0, project=True).as_dict())
    assert res["ok"], res.get("error")
    assert res["id"] == "fig-1-3-b/default/seed-0/projected"
    assert res["projected"]["requests"] == 2 and res["events_left_out"] == 2  # the two `when:` doors
