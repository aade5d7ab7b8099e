"""The learned travel-time table (book §6.2.2): MLE updates, persistence, fallbacks, the prior,
bad input refused, corrupt files rebuilt, two writers."""

from __future__ import annotations

import math
import multiprocessing
import sqlite3
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from src_agent.tours.travel_times import (
    FILE_NAME,
    NOMINAL_SPEED,
    PRIOR_MIN_STD,
    TravelTimes,
    default_path,
)

POSITIONS = {"a": (0.0, 0.0), "b": (3.0, 4.0), "c": (10.0, 0.0), "central-area": (5.0, 5.0)}


def table(path: Path) -> TravelTimes:
    return TravelTimes(path / FILE_NAME, POSITIONS)


def test_the_estimate_is_the_maximum_likelihood_gaussian_after_every_example(tmp_path: Path) -> None:
    times = table(tmp_path)
    xs = [41.0, 37.5, 90.25, 12.0, 55.5, 55.5, 300.0, 0.0]
    for k, x in enumerate(xs, start=1):
        est = times.record("a", "b", x, at=10.0 * k)
        again = times.estimate("a", "b")
        assert est == again and est.n == k and not est.prior and not est.reverse
        assert est.mean == pytest.approx(np.mean(xs[:k]), abs=1e-9)
        assert est.std == pytest.approx(np.std(xs[:k], ddof=0), abs=1e-9)  # the MLE, not ddof=1
    assert times.examples() == len(xs)


def test_the_table_persists_across_reopening(tmp_path: Path) -> None:
    with table(tmp_path) as times:
        times.record("a", "b", 30.0)
        times.record("a", "b", 50.0)
        times.record("b", "c", 20.0, at=5.0)
    with table(tmp_path) as times:
        assert times.examples() == 3
        est = times.estimate("a", "b")
        assert (est.n, est.mean, est.std) == (2, 40.0, 10.0)
        assert [(p.src, p.dst, p.n) for p in times.pairs()] == [("a", "b", 2), ("b", "c", 1)]
        rows = sqlite3.connect(tmp_path / FILE_NAME).execute(
            "SELECT src, dst, seconds, recorded_at FROM examples"
        )
        assert rows.fetchall()[-1] == ("b", "c", 20.0, 5.0)


def test_a_pair_without_examples_falls_back_to_the_reverse_then_to_the_prior(tmp_path: Path) -> None:
    times = table(tmp_path)
    times.record("b", "a", 25.0)
    back = times.estimate("a", "b")
    assert (back.mean, back.n, back.reverse, back.prior) == (25.0, 1, True, False)
    prior = times.estimate("a", "c")
    assert prior.prior and prior.n == 0
    assert prior.mean == pytest.approx(10.0 / NOMINAL_SPEED)
    assert prior.std >= max(prior.mean, PRIOR_MIN_STD)  # wide: it knows the distance, not the crowd
    assert times.estimate("a", "a").mean == 0.0


@pytest.mark.parametrize("bad", [-1.0, -1e-9, math.nan, math.inf, -math.inf, "30", None, True])
def test_bad_times_are_refused_and_nothing_is_stored(tmp_path: Path, bad: object) -> None:
    times = table(tmp_path)
    with pytest.raises(ValueError, match="a -> b"):
        times.record("a", "b", bad)  # type: ignore[arg-type]
    assert times.examples() == 0 and times.pairs() == []


def test_unknown_names_are_refused_by_name(tmp_path: Path) -> None:
    times = table(tmp_path)
    with pytest.raises(ValueError, match="'mona-lisa'"):
        times.record("a", "mona-lisa", 10.0)
    with pytest.raises(ValueError, match="'mona-lisa'"):
        times.estimate("mona-lisa", "a")
    with pytest.raises(ValueError, match="two different"):
        times.record("a", "a", 10.0)
    assert times.examples() == 0


def test_without_positions_any_name_is_recorded_but_there_is_no_prior(tmp_path: Path) -> None:
    times = TravelTimes(tmp_path / FILE_NAME)
    times.record("x", "y", 12.0)
    assert times.estimate("y", "x").reverse
    with pytest.raises(ValueError, match="no positions"):
        times.estimate("x", "z")


@pytest.mark.parametrize(
    "content",
    [b"this is not a database, it is a shopping list\n" * 40, b"SQLite format 3\x00" + b"\xff" * 4000],
    ids=["not-sqlite", "damaged"],
)
def test_a_corrupt_file_is_moved_aside_and_rebuilt_with_a_warning(tmp_path: Path, content: bytes) -> None:
    path = tmp_path / FILE_NAME
    path.write_bytes(content)
    with pytest.warns(RuntimeWarning, match=FILE_NAME):
        times = TravelTimes(path, POSITIONS)
    aside = tmp_path / f"{FILE_NAME}.corrupt-1"
    assert aside.read_bytes() == content and times.rebuilt == [aside]
    times.record("a", "b", 33.0)
    assert times.examples() == 1 and times.estimate("a", "b").mean == 33.0
    times.close()
    path.write_bytes(content)  # again: the first one is kept, the next gets the next number
    with pytest.warns(RuntimeWarning):
        TravelTimes(path, POSITIONS).close()
    assert (tmp_path / f"{FILE_NAME}.corrupt-2").exists()


def test_a_database_of_another_schema_is_moved_aside_too(tmp_path: Path) -> None:
    path = tmp_path / FILE_NAME
    db = sqlite3.connect(path)
    db.execute("CREATE TABLE recipes (name TEXT)")
    db.commit()
    db.close()
    with pytest.warns(RuntimeWarning, match="recipes|no table"):
        times = TravelTimes(path, POSITIONS)
    assert times.examples() == 0
    times.record("c", "b", 8.0)
    assert times.estimate("c", "b").n == 1


def test_default_path_follows_rhino_data_dir(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RHINO_DATA_DIR", str(tmp_path))
    assert default_path() == tmp_path.resolve() / FILE_NAME
    monkeypatch.delenv("RHINO_DATA_DIR")
    assert default_path().parent.name == "data"


def _writer(path: str, src: str, count: int) -> None:
    times = TravelTimes(path, POSITIONS)
    for k in range(count):
        times.record(src, "central-area", float(k))
    times.close()


def test_two_processes_record_into_one_table_without_losing_an_update(tmp_path: Path) -> None:
    path = tmp_path / FILE_NAME
    TravelTimes(path, POSITIONS).close()
    ctx = multiprocessing.get_context("fork")
    procs = [ctx.Process(target=_writer, args=(str(path), src, 40)) for src in ("a", "a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(30)
        assert p.exitcode == 0
    with TravelTimes(path, POSITIONS) as times:
        assert times.examples() == 120
        est = times.estimate("a", "central-area")
        assert est.n == 80 and est.mean == pytest.approx(19.5)
        assert est.std == pytest.approx(np.std(list(range(40)) * 2), abs=1e-9)


@pytest.fixture(scope="module")
def shared(tmp_path_factory: pytest.TempPathFactory) -> TravelTimes:
    return TravelTimes(tmp_path_factory.mktemp("hyp") / FILE_NAME, POSITIONS)


@settings(max_examples=150, deadline=None)
@given(st.floats(allow_nan=True, allow_infinity=True) | st.integers(min_value=-(10**6), max_value=10**20))
def test_record_then_estimate_never_raises_for_a_good_time_and_refuses_the_rest(
    shared: TravelTimes, x: float
) -> None:
    before = shared.examples()
    if math.isfinite(x) and x >= 0:
        est = shared.record("a", "c", x)
        assert shared.estimate("a", "c") == est and est.n >= 1
        assert math.isfinite(est.mean) and not math.isnan(est.std)
        assert shared.examples() == before + 1
    else:
        with pytest.raises(ValueError):
            shared.record("a", "c", x)
        assert shared.examples() == before
