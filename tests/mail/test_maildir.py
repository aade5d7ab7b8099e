"""Maildir storage: durable delivery into new/, acknowledgement by rename into cur/ with S."""

from __future__ import annotations

import os
import re
import stat

import pytest
from hypothesis import given
from hypothesis import strategies as st

from maildrop import Maildir, MaildirError, delivery_time, make_root, person_of


def test_deliver_then_acknowledge(tmp_path):
    box = Maildir(tmp_path, "rhino")
    a, b = box.deliver(b"Subject: a\n\nfirst"), box.deliver(b"Subject: b\n\nsecond")
    assert box.new_ids() == [a, b] and box.cur_ids() == []
    assert os.listdir(box.tmp) == []  # written to tmp/, renamed into new/
    assert box.read(a).endswith(b"first")
    assert box.mark_seen(a) is True
    assert box.new_ids() == [b] and box.cur_ids() == [a]
    assert os.listdir(box.cur) == [a + ":2,S"]
    assert box.read(a).endswith(b"first") and not box.is_new(a)
    assert box.mark_seen(a) is False  # acknowledging twice is harmless
    with pytest.raises(KeyError):
        box.mark_seen("123.M1P1Q1.nowhere")
    with pytest.raises(MaildirError):
        box.mark_seen("../../etc/passwd")
    assert abs(delivery_time(a) - os.path.getmtime(box.cur / (a + ":2,S"))) < 5


@pytest.mark.parametrize(
    "address,person",
    [
        ("rhino@a-wing.local", "rhino"),
        ("Rhino+tcx@A-Wing.Local", "rhino"),
        ("<michael@a-wing.local>", "michael"),
    ],
)
def test_person_of_local_addresses(address, person):
    assert person_of(address, "a-wing.local") == person


@pytest.mark.parametrize(
    "address",
    [
        "bob@gmail.com",
        "",
        "rhino",
        "rhino\n@a-wing.local",
        "rhino+x\ry@a-wing.local",
        "rhino+a b@a-wing.local",
        "<>",
        "../x@a-wing.local",
        "a b@a-wing.local",
        "x@a-wing.local.evil.com",
    ],
)
def test_other_addresses_have_no_mailbox(address):
    with pytest.raises(MaildirError):
        person_of(address, "a-wing.local")


def test_files_that_are_no_maildir_names_are_ignored(tmp_path):
    box = Maildir(tmp_path, "rhino")
    (box.new / ".hidden").write_bytes(b"x")
    (box.new / "bad name with spaces").write_bytes(b"x")
    assert box.new_ids() == []
    assert Maildir(tmp_path, "nobody", create=False).new_ids() == []


@pytest.mark.parametrize("umask", [0o000, 0o022, 0o277])
def test_maildirs_and_messages_are_private_whatever_the_umask(tmp_path, umask):
    root = tmp_path / "run" / "mail"
    old = os.umask(umask)
    try:
        box = Maildir(root, "rhino")
        msg_id = box.deliver(b"Subject: a\n\nprivate")
    finally:
        os.umask(old)
    for d in (root, box.path, box.tmp, box.new, box.cur):
        assert oct(stat.S_IMODE(d.stat().st_mode)) == "0o700", d
    assert oct(stat.S_IMODE((box.new / msg_id).stat().st_mode)) == "0o600"
    box.mark_seen(msg_id)
    assert oct(stat.S_IMODE(next(box.cur.iterdir()).stat().st_mode)) == "0o600"


def test_an_existing_world_readable_maildir_is_made_private(tmp_path):
    root = tmp_path / "mail"
    for d in ("rhino/tmp", "rhino/new", "rhino/cur"):
        (root / d).mkdir(parents=True)
        os.chmod(root / d, 0o755)
    os.chmod(root, 0o755)
    os.chmod(root / "rhino", 0o755)
    assert make_root(root) == root and stat.S_IMODE(root.stat().st_mode) == 0o700
    box = Maildir(root, "rhino")
    assert {stat.S_IMODE(d.stat().st_mode) for d in (box.path, box.tmp, box.new, box.cur)} == {0o700}


def test_a_trashed_message_is_acknowledged_but_not_listed_as_acknowledged_mail(tmp_path):
    box = Maildir(tmp_path, "rhino")
    a, b = box.deliver(b"Subject: a\n\n"), box.deliver(b"Subject: b\n\n")
    assert box.mark_seen(a) and box.mark_seen(b, trashed=True)
    assert os.listdir(box.cur) and sorted(os.listdir(box.cur)) == sorted([a + ":2,S", b + ":2,ST"])
    assert box.cur_ids() == [a, b] and box.cur_ids(trashed=False) == [a]
    assert box.mark_seen(b) is False and box.read(b) == b"Subject: b\n\n"


@given(st.text(max_size=80))
def test_person_of_any_text_is_a_safe_folder_name_or_a_maildir_error(text):
    for address in (text, f"{text}@a-wing.local", f"<{text}@A-Wing.Local>", f"rhino+{text}@a-wing.local"):
        try:
            person = person_of(address, "a-wing.local")
        except MaildirError:
            continue
        assert re.fullmatch(r"[a-z0-9][a-z0-9._-]{0,63}", person) and ".." not in person
        assert person_of(f"{person}@a-wing.local", "a-wing.local") == person


@given(st.from_regex(r"[a-z0-9][a-z0-9._-]{0,20}", fullmatch=True), st.text(alphabet="abcXYZ019._-+"))
def test_every_spelling_of_a_local_address_names_one_person(person, tag):
    if ".." in person:
        return
    spellings = [f"{person}@a-wing.local", f"{person.upper()}@A-WING.LOCAL", f"<{person}+{tag}@a-wing.local>"]
    assert {person_of(s, "a-wing.local") for s in spellings} == {person}
