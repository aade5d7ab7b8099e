"""Message-ID keys: any header text gives a key or '' (no id), never an exception."""

from __future__ import annotations

import re

import pytest
from hypothesis import given
from hypothesis import strategies as st

from modules.email_server.dedupe import MessageIds, message_key, message_key_of

KEY = re.compile(r"<[^<>\s\x00-\x1f\x7f]{1,998}>")


@pytest.mark.parametrize(
    "value,key",
    [
        ("<q1@a-wing.local>", "<q1@a-wing.local>"),
        ("  <q1@a-wing.local>  ", "<q1@a-wing.local>"),
        ("\n <q1@\n a-wing.local>", "<q1@a-wing.local>"),
        ("(a comment) <q1@a-wing.local> (more)", "<q1@a-wing.local>"),
        ("q1@a-wing.local", "<q1@a-wing.local>"),  # some mailers forget the brackets
        ("<Q1@A-Wing.local>", "<Q1@A-Wing.local>"),  # compared exactly
        ("", ""),
        ("   ", ""),
        ("<>", ""),
        ("<" + "x" * 999 + ">", ""),
    ],
)
def test_message_key(value, key):
    assert message_key(value) == key


@given(st.text(max_size=300))
def test_any_text_gives_a_key_or_nothing_and_the_key_is_its_own_key(text):
    key = message_key(text)
    assert key == "" or KEY.fullmatch(key)
    assert message_key(key) == key


@given(st.binary(max_size=400))
def test_any_bytes_give_a_key_or_nothing(raw):
    key = message_key_of(raw)
    assert key == "" or KEY.fullmatch(key)


def test_message_key_of_reads_the_headers_only():
    raw = b"Subject: x\r\nMessage-ID: <a@b>\r\n\r\nMessage-ID: <not@this>\r\n"
    assert message_key_of(raw) == "<a@b>"
    assert message_key_of(b"Subject: no id\n\nMessage-ID: <body@x>\n") == ""


def test_message_ids_keep_the_first_and_forget_the_least_recently_met():
    ids = MessageIds(limit=2)
    ids.add("<a>", "1")
    ids.add("<a>", "2")
    ids.add("<b>", "3")
    assert ids.first("<a>") == "1"  # met again: <b> is now the oldest
    ids.add("<c>", "4")
    assert (ids.first("<a>"), ids.first("<b>"), ids.first("<c>"), len(ids)) == ("1", None, "4", 2)
    ids.add("", "5")
    assert len(ids) == 2
