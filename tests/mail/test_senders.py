"""Who may give the robot a job by mail (issue #20): the sender rule, and the inbox that keeps
refused mail in `.Refused` instead of announcing it. In-process; the processes are in
`test_email_senders.py`."""

from __future__ import annotations

import email.utils
import logging
import os
import stat

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from maildrop import Maildir, MaildirError
from maps.satd import SatdMap
from modules.email_server.decode import header_of
from modules.email_server.inbox import REASON_HEADER, Inbox, refused_folder
from modules.email_server.senders import Senders, refusal
from tests.mail.conftest import AWING, stored

MUSEUM = Senders.of_map(SatdMap.load("museum"))
PEOPLE = ("michael", "dieter", "wolfram", "librarian", "hanno", "jan", "oleg")


def test_the_senders_of_a_map_are_its_people_or_with_none_its_mail_domain():
    assert AWING.people == {f"{p}@a-wing.local" for p in PEOPLE} and AWING.domain == "a-wing.local"
    assert (MUSEUM.people, MUSEUM.domain, MUSEUM.robot) == (
        frozenset(),
        "museum.local",
        "minerva@museum.local",
    )


@pytest.mark.parametrize(
    "from_header,return_path",
    [
        ("wolfram@a-wing.local", "<wolfram@a-wing.local>"),
        ("Wolfram Burgard <Wolfram@A-Wing.Local>", "<wolfram@a-wing.local>"),
        ('"Michael" <michael@a-wing.local>', "<MICHAEL@a-wing.local>"),
        ("librarian@a-wing.local (the librarian)", "librarian@a-wing.local"),
    ],
)
def test_a_known_person_whose_from_is_the_envelope_sender_may_give_jobs(from_header, return_path):
    assert refusal(from_header, return_path, AWING) is None


@pytest.mark.parametrize(
    "from_header,return_path,reason",
    [
        ("wolfram@a-wing.local", None, "no envelope sender (Return-Path)"),
        ("wolfram@a-wing.local", "  ", "no envelope sender (Return-Path)"),
        ("wolfram@a-wing.local", "<>", "the null envelope sender <> (a bounce)"),
        (None, "<wolfram@a-wing.local>", "no From: address (the envelope sender is wolfram@a-wing.local)"),
        (
            "boss@example.com",
            "<q@a-wing.local>",
            "From: boss@example.com is not the envelope sender q@a-wing.local",
        ),
        (
            "Michael <michael@a-wing.local>",
            "<mallory@a-wing.local>",
            "From: michael@a-wing.local is not the envelope sender mallory@a-wing.local",
        ),
        ("boss@example.com", "<boss@example.com>", "boss@example.com is no person the robot knows"),
        ("q1@a-wing.local", "<q1@a-wing.local>", "q1@a-wing.local is no person the robot knows"),
        ("wolfram+x@a-wing.local", "<wolfram+x@a-wing.local>", "wolfram+x@a-wing.local is no person"),
        ("rhino@a-wing.local", "<rhino@a-wing.local>", "rhino@a-wing.local is no person the robot knows"),
        (
            "wolfram@a-wing.local, michael@a-wing.local",
            "<michael@a-wing.local>",
            "is not the envelope sender michael@a-wing.local",
        ),
    ],
)
def test_strangers_forged_froms_and_mail_without_an_envelope_sender_are_refused(
    from_header, return_path, reason
):
    said = refusal(from_header, return_path, AWING)
    assert said is not None and reason in said and "\n" not in said


@pytest.mark.parametrize(
    "from_header,return_path,reason",
    [
        ("Ada <ada@museum.local>", "<ada@museum.local>", None),
        ("ADA@Museum.Local", "<ada@museum.local>", None),
        ("boss@example.com", "<boss@example.com>", "boss@example.com is no address of museum.local"),
        ("minerva@museum.local", "<minerva@museum.local>", "the robot's own address"),
        ("ada@museum.local", "<bob@museum.local>", "is not the envelope sender"),
        ("ada@museum.local", "<>", "null envelope sender"),
    ],
)
def test_on_a_map_without_people_its_mail_domain_may_give_jobs(from_header, return_path, reason):
    said = MUSEUM.refusal(from_header, return_path)
    assert said == reason if reason is None else reason in (said or "")


def test_the_topmost_return_path_of_a_stored_mail_is_the_envelope_sender():
    forged = b"Return-Path: <michael@a-wing.local>\nFrom: michael@a-wing.local\nSubject: x\n\nhi\n"
    assert AWING.refusal_of(stored(forged, "mallory@a-wing.local")) == (
        "From: michael@a-wing.local is not the envelope sender mallory@a-wing.local"
    )
    assert AWING.refusal_of(stored(forged, "michael@a-wing.local")) is None
    assert (
        AWING.refusal_of(forged.replace(b"Return-Path", b"X-Return-Path"))
        == "no envelope sender (Return-Path)"
    )
    assert AWING.refusal_of(os.urandom(500).replace(b"\n", b"")) == "no envelope sender (Return-Path)"
    long = "x" * 5000 + "@a-wing.local"
    said = AWING.refusal_of(stored(f"From: {long}\n\n".encode(), long))
    assert said is not None and len(said) < 200


def _accepted(from_header: str | None, return_path: str | None, people: frozenset[str]) -> bool:
    """The rule, said once more in the simplest way."""
    envelope = email.utils.parseaddr(return_path or "")[1].strip().lower()
    sender = email.utils.parseaddr(from_header or "")[1].strip().lower()
    return bool(return_path and return_path.strip() and envelope) and sender == envelope and sender in people


ADDRESSES = st.sampled_from(
    [f"{p}@a-wing.local" for p in PEOPLE] + ["rhino@a-wing.local", "q1@a-wing.local", "boss@example.com", ""]
)


@st.composite
def header_values(draw: st.DrawFn) -> str | None:
    """Header values: anything, or an address as mailers write it (case, display name, brackets)."""
    if draw(st.booleans()):
        return draw(st.none() | st.text(max_size=60))
    address = draw(ADDRESSES)
    if draw(st.booleans()):
        address = address.upper()
    form = draw(st.sampled_from(["{a}", "<{a}>", "Some One <{a}>", '"{t}" <{a}>', "{a} ({t})", " {a} ,{t}"]))
    return form.format(a=address, t=draw(st.text(max_size=12)))


@settings(max_examples=400, deadline=None)
@given(header_values(), header_values())
def test_the_rule_never_raises_and_accepts_exactly_a_known_person_sending_as_himself(
    from_header, return_path
):
    said = refusal(from_header, return_path, AWING)
    assert said is None or (isinstance(said, str) and said and "\n" not in said)
    assert (said is None) == _accepted(from_header, return_path, AWING.people)
    museum = MUSEUM.refusal(from_header, return_path)
    assert museum is None or isinstance(museum, str)


# ---------------------------------------------------------------- the Maildir folder of refused mail
def test_moving_a_message_into_a_folder_is_durable_private_and_idempotent(tmp_path):
    box = Maildir(tmp_path, "rhino")
    folder = refused_folder(box)
    assert folder.path == box.path / ".Refused" and folder.exists
    msg_id = box.deliver(b"Subject: a\n\nbody\n")
    assert box.move_to(msg_id, folder, b"X-Why: because\n")
    assert box.new_ids() == [] and box.cur_ids() == [] and folder.cur_ids() == [msg_id]
    assert os.listdir(folder.cur) == [msg_id + ":2,"] and os.listdir(folder.tmp) == []
    assert folder.read(msg_id) == b"X-Why: because\nSubject: a\n\nbody\n"
    assert stat.S_IMODE(os.stat(folder.cur / (msg_id + ":2,")).st_mode) == 0o600
    assert {stat.S_IMODE(d.stat().st_mode) for d in (folder.path, folder.tmp, folder.new, folder.cur)} == {
        0o700
    }
    assert box.move_to(msg_id, folder) is False  # moved before
    with pytest.raises(KeyError):
        box.move_to("1.M1P1Q1.nowhere", folder)
    # a crash after the copy and before the original went: the next move replaces the copy
    again = box.deliver(b"Subject: b\n\n")
    (folder.cur / (again + ":2,")).write_bytes(b"X-Why: half\nSubject: b\n\n")
    assert (
        box.move_to(again, folder, b"X-Why: whole\n")
        and folder.read(again) == b"X-Why: whole\nSubject: b\n\n"
    )
    assert folder.cur_ids() == [msg_id, again]
    for bad in ("../x", ".Refused", "a/b", "x" * 65):
        with pytest.raises(MaildirError):
            Maildir(tmp_path, "rhino", folder=bad)


# ---------------------------------------------------------------- the inbox
def mail(sender: str, subject: str, message_id: str = "") -> bytes:
    mid = f"Message-ID: {message_id}\n" if message_id else ""
    head = f"From: {sender}\nTo: rhino@a-wing.local\nSubject: {subject}\n{mid}"
    return f"{head}\nBring the red letter to Jan.\n".encode()


def test_refused_mail_is_never_returned_listed_or_newest_and_is_kept_with_its_reason(tmp_path, caplog):
    box = Maildir(tmp_path, "rhino")
    raws = [
        stored(mail("michael@a-wing.local", "ok"), "michael@a-wing.local"),
        stored(mail("michael@a-wing.local", "forged"), "mallory@a-wing.local"),
        stored(mail("boss@example.com", "boss"), "boss@example.com"),  # as another mail server would
        stored(mail("q1@a-wing.local", "stranger"), "q1@a-wing.local"),
        mail("wolfram@a-wing.local", "dropped into the Maildir by hand"),
    ]
    ok, forged, boss, stranger, dropped = ids = [box.deliver(raw) for raw in raws]
    original = dict(zip(ids, raws, strict=True))
    inbox = Inbox(box, AWING)
    assert inbox.newest()["id"] == ok  # LAST-EMAIL at start: not the newer refused mail
    assert [m["id"] for m in inbox.unacked()] == [ok]
    with caplog.at_level(logging.INFO, logger="modules.email_server"):
        assert [m["id"] for m in inbox.scan()] == [ok]
        assert inbox.scan() == []
    assert box.new_ids() == [ok] and box.cur_ids() == [] and inbox.refused == 4
    folder = refused_folder(box)
    assert folder.cur_ids() == [forged, boss, stranger, dropped]
    reasons = {
        forged: "From: michael@a-wing.local is not the envelope sender mallory@a-wing.local",
        boss: "boss@example.com is no person the robot knows",
        stranger: "q1@a-wing.local is no person the robot knows",
        dropped: "no envelope sender (Return-Path)",
    }
    for msg_id, reason in reasons.items():
        assert folder.read(msg_id) == f"{REASON_HEADER}: {reason}\n".encode() + original[msg_id]
        assert header_of(folder.read(msg_id), REASON_HEADER) == reason
        (record,) = [r for r in caplog.records if msg_id in r.getMessage()]
        assert record.levelno == logging.WARNING and reason in record.getMessage()
    assert [m["id"] for m in Inbox(box, AWING).scan()] == [ok]  # after a restart: the same
    assert inbox.newest()["id"] == ok and [m["id"] for m in inbox.unacked()] == [ok]


def test_a_refused_mail_s_message_id_is_not_remembered(tmp_path):
    """A forged mail with the Message-ID of a real one must not make the real one a quiet copy."""
    box = Maildir(tmp_path, "rhino")
    inbox = Inbox(box, AWING)
    box.deliver(
        stored(mail("wolfram@a-wing.local", "forged", "<red-1@a-wing.local>"), "mallory@a-wing.local")
    )
    assert inbox.scan() == []
    real = box.deliver(stored(mail("wolfram@a-wing.local", "real", "<red-1@a-wing.local>")))
    assert [m["id"] for m in inbox.scan()] == [real] and inbox.duplicates == 0
    copy = box.deliver(
        stored(mail("wolfram@a-wing.local", "copy", "<red-1@a-wing.local>"), "jan@a-wing.local")
    )
    assert inbox.scan() == [] and inbox.duplicates == 0 and inbox.refused == 2
    assert copy in refused_folder(box).cur_ids()  # a refused copy is refused, not merged


def test_the_museum_takes_tours_from_its_visitors(tmp_path):
    box = Maildir(tmp_path, "minerva")
    inbox = Inbox(box, MUSEUM)
    ada = box.deliver(stored(mail("ada@museum.local", "Tour"), "ada@museum.local", "minerva@museum.local"))
    box.deliver(stored(mail("boss@example.com", "Tour"), "boss@example.com", "minerva@museum.local"))
    assert [m["id"] for m in inbox.scan()] == [ada] and inbox.refused == 1
