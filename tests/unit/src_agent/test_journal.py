"""The SRC's journal (SQLite): what a crash, a torn write or garbage leaves of it, and request ids."""

from __future__ import annotations

import json
import os
import shutil
import sqlite3
import stat

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from src_agent.courier import Courier
from src_agent.journal import Journal, MemoryJournal
from src_agent.knowledge import MapKnowledge
from src_agent.rpl import Interpreter, VirtualClock

KM = MapKnowledge.from_map_file()


def records(n: int) -> list[dict]:
    return [{"type": "request", "request": {"id": f"r{i}", "n": i}} for i in range(1, n + 1)]


def test_records_and_counters_survive_reopening_and_files_are_private(tmp_path):
    j = Journal(tmp_path / "j")
    for rec in records(5):
        j.append(rec)
    assert [j.next_value("request") for _ in range(3)] == [1, 2, 3]
    j.close()
    j = Journal(tmp_path / "j")
    assert j.replay() == records(5) and j.next_value("request") == 4 and not j.dropped
    assert stat.S_IMODE(os.stat(tmp_path / "j").st_mode) == 0o600


def test_a_transition_commits_all_its_records_or_after_a_crash_none(tmp_path):
    j = Journal(tmp_path / "j")
    j.append({"type": "before"})
    j._db.execute("BEGIN IMMEDIATE")  # a transition under way when the process dies:
    j._db.execute('INSERT INTO records (body) VALUES (\'{"type":"state","value":"delivered"}\')')
    shutil.copy(tmp_path / "j", tmp_path / "crashed")  # what the disk holds at that moment
    if (tmp_path / "j-wal").exists():
        shutil.copy(tmp_path / "j-wal", tmp_path / "crashed-wal")
    again = Journal(tmp_path / "crashed")
    assert again.replay() == [{"type": "before"}]  # the half transition never happened


def test_a_torn_write_and_garbage_at_the_end_of_the_log_are_reported_and_the_rest_kept(tmp_path):
    j = Journal(tmp_path / "j")
    for rec in records(20):
        j.append(rec)
    shutil.copy(tmp_path / "j", tmp_path / "k")
    shutil.copy(tmp_path / "j-wal", tmp_path / "k-wal")  # a copy as a crash leaves it (never closed)
    size = os.path.getsize(tmp_path / "k-wal")
    os.truncate(tmp_path / "k-wal", size - 1000)  # the last write torn
    with open(tmp_path / "k-wal", "ab") as fh:
        fh.write(b"\xff\xfegarbage" * 9)
    k = Journal(tmp_path / "k")
    assert k.replay() == records(19) and k.dropped.bytes > 0  # the torn record is gone, and it is said
    k.append({"type": "after"})
    k.close()
    assert Journal(tmp_path / "k").replay() == [*records(19), {"type": "after"}]  # appends are not lost


def test_a_legacy_text_journal_with_a_torn_line_and_a_non_utf8_byte_is_taken_over(tmp_path):
    lines = [json.dumps(r) for r in records(3)]
    (tmp_path / "j").write_bytes(
        "\n".join(lines).encode() + b'\n{"type":"state","value":"\xff"}\n{"type":"requ'
    )
    j = Journal(tmp_path / "j")
    assert j.replay() == records(3)
    assert j.dropped.records == 2 and j.dropped.quarantine == "j.quarantine-1"
    assert (tmp_path / "j.quarantine-1").read_bytes().endswith(b'{"type":"requ')  # kept, not lost


def test_rows_that_are_not_records_are_quarantined(tmp_path):
    j = Journal(tmp_path / "j")
    for rec in records(3):
        j.append(rec)
    j.close()
    db = sqlite3.connect(tmp_path / "j")
    db.execute("INSERT INTO records (body) VALUES (?)", (b"\xff\xfe",))
    db.execute("INSERT INTO records (body) VALUES ('[1, 2]')")
    db.commit()
    db.close()
    j = Journal(tmp_path / "j")
    assert j.replay() == records(3) and j.dropped.records == 2


def test_a_damaged_database_gives_back_the_records_before_the_damage(tmp_path):
    j = Journal(tmp_path / "j")
    for i in range(3000):
        j.append({"type": "pad", "i": i, "text": "x" * 50})
    j.next_value("request")
    j._db.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    j.close()
    os.truncate(tmp_path / "j", os.path.getsize(tmp_path / "j") // 2)
    j = Journal(tmp_path / "j")
    kept = j.replay()
    ids = [r["i"] for r in kept]
    assert 500 < len(kept) < 3000 and ids == sorted(set(ids)) and ids[:500] == list(range(500))
    assert j.dropped.bytes > 0 and j.dropped.quarantine
    assert j.next_value("request") == 2  # the counter was taken over: ids never repeat


@settings(max_examples=60, suppress_health_check=[HealthCheck.function_scoped_fixture], deadline=None)
@given(st.binary(max_size=3000))
def test_whatever_bytes_the_file_holds_the_journal_opens(tmp_path, data):
    path = tmp_path / f"j{abs(hash(data))}"
    path.write_bytes(data)
    j = Journal(path)
    j.append({"type": "ok"})
    assert j.replay()[-1] == {"type": "ok"}
    j.close()


def courier(journal) -> Courier:
    return Courier(Interpreter(VirtualClock(), seed=0), KM, lambda kind, **d: None, journal=journal)


def test_request_ids_never_repeat_across_restarts_even_when_the_record_is_lost(tmp_path):
    j = Journal(tmp_path / "j")
    c = courier(j)
    ids = [
        c.add_request({"item": "red-letter", "to": "michael-desk", "at": "meeting-table"}).id
        for _ in range(2)
    ]
    j._db.execute("DELETE FROM records WHERE body LIKE '%\"r2\"%'")  # r2's record lost
    j.close()
    j = Journal(tmp_path / "j")
    c2 = courier(j)
    c2.recover(j.replay())
    new = c2.add_request({"item": "green-book", "to": "jan-desk", "at": "librarian-desk"}).id
    assert ids == ["r1", "r2"] and new == "r3"


def test_delivered_and_the_final_request_record_commit_together(tmp_path):
    j = Journal(tmp_path / "j")
    c = courier(j)
    r = c.add_request({"item": "red-letter", "to": "michael-desk", "at": "meeting-table"})
    before = len(j)
    heard: list[tuple[str, int]] = []
    c.on_saved.append(lambda req: heard.append((req.status, len(j))))  # a listener: the completion mail
    j._db.set_trace_callback(lambda sql: commits.append(sql) if sql == "COMMIT" else None)
    commits: list[str] = []
    c._delivered(None, r.id)
    assert len(j) == before + 2 and len(commits) == 1  # "delivered" and the request's record: one transaction
    assert heard == [("delivered", before + 2)]  # the mail is said only once both are on record


@pytest.mark.parametrize(
    "bad", [{"type": "request", "request": {"id": 3}}, {"type": "request"}, {"type": "container"}]
)
def test_records_that_do_not_fit_are_counted_not_fatal(bad):
    c = courier(MemoryJournal())
    good = {"type": "request", "request": {"id": "r1", "item": "x", "to": "jan-desk"}}
    assert c.recover([good, bad]) == 1 and c.dropped_records == 1
