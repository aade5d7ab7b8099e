"""`rhino tours stats`, its handler called in-process on a temporary table."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import pytest

from rhino_cli import tours_cmd
from src_agent.tours.travel_times import TravelTimes


def run(db: Path, as_json: bool, capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = tours_cmd.stats(argparse.Namespace(db=str(db), json=as_json))
    out, err = capsys.readouterr()
    return code, out, err


def test_stats_of_a_table(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "t.sqlite"
    with TravelTimes(db) as times:
        for x in (30.0, 40.0, 50.0):
            times.record("watt-engine", "model-t", x)
        times.record("model-t", "bicycle", 12.5)
    code, out, _ = run(db, True, capsys)
    assert code == 0
    data = json.loads(out)
    assert data["db"] == str(db) and data["examples"] == 4
    first = data["pairs"][1]
    assert (first["from"], first["to"], first["n"], first["mean"]) == ("watt-engine", "model-t", 3, 40.0)
    assert first["std"] == pytest.approx((200 / 3) ** 0.5)
    code, out, _ = run(db, False, capsys)
    assert code == 0 and "watt-engine" in out and "4 examples over 2 directed pairs" in out


def test_a_missing_table_is_zero_examples_not_an_error(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "none.sqlite"
    code, out, _ = run(db, False, capsys)
    assert code == 0 and "no travel-time table" in out and "0 examples" in out
    code, out, _ = run(db, True, capsys)
    assert code == 0 and json.loads(out) == {"db": str(db), "examples": 0, "pairs": []}
    assert not db.exists()  # reading creates nothing


def test_a_corrupt_table_is_rebuilt_with_a_warning(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    db = tmp_path / "t.sqlite"
    db.write_bytes(b"garbage " * 100)
    code, out, err = run(db, True, capsys)
    assert code == 0 and json.loads(out)["examples"] == 0
    assert "warning" in err and str(db) in err and "t.sqlite.corrupt-1" in err


def project(capsys: pytest.CaptureFixture[str], db: Path, **kw: object) -> tuple[int, str, str]:
    args = {"budget": 360.0, "topic": None, "exhibits": None, "n": 5, "seed": 0, "db": str(db), "json": True}
    code = tours_cmd.project(argparse.Namespace(**{**args, **kw}))
    out, err = capsys.readouterr()
    return code, out, err


def test_project_from_a_table_and_from_the_prior(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    db = tmp_path / "t.sqlite"
    code, out, _ = project(capsys, db)  # no table yet: the prior
    assert code == 0 and json.loads(out)["examples"] == 0 and not db.exists()
    with TravelTimes(db) as times:  # each trip three times alike: a table that knows them exactly
        for _ in range(3):
            times.record("central-area", "watt-engine", 20.0)
            times.record("watt-engine", "central-area", 18.0)
    code, out, _ = project(capsys, db, exhibits="watt-engine")
    data = json.loads(out)
    assert code == 0 and data["examples"] == 6 and data["n"] == 5
    assert data["mean"] == pytest.approx(20.0 + 90.0 + 18.0, abs=0.5)  # the watt engine's talk is 90 s
    with TravelTimes(db) as times:
        assert times.examples() == 6  # projecting wrote nothing


def test_project_refuses_an_unknown_topic_in_one_line(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    code, out, err = project(capsys, tmp_path / "t.sqlite", topic="opera")
    assert code == 2 and not out and err.count("\n") == 1 and "unknown topic 'opera'" in err
