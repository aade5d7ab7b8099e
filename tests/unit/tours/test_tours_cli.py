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
