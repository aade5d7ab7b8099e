"""Maildir storage: durable delivery into new/, acknowledgement by rename into cur/ with S."""

from __future__ import annotations

import os

import pytest

from modules.mail_stub.maildir import Maildir, MaildirError, delivery_time, person_of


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
    ["bob@gmail.com", "", "rhino", "../x@a-wing.local", "a b@a-wing.local", "x@a-wing.local.evil.com"],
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
