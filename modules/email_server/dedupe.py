"""Which Message-IDs the robot has had already, so that a mail stored twice is one request.

A mail lands in the robot's Maildir twice when a client resends it after a lost 250 (or after a
451, when the stub had stored some copies), when it comes once directly and once through a
list, or when someone simply sends it again. Each copy is a file of its own, so only the
Message-ID says they are one mail. Mail without a Message-ID is never merged: two such mails
with the same text may well be two requests.

The memory is derived from the Maildir rather than kept beside it. At start the newest
`REMEMBER` acknowledged messages of `cur/` are read as far as their headers; from then on every
scanned message is added. An index file would be a second truth, and a crash between a rename
into `cur/` and the index write would make the two disagree; reading the headers of at most
`REMEMBER` files (`HEAD_LIMIT` bytes each, headers only parsed) costs well under a second at
start (0.3 s for 1000 mails with 20 `Received` lines each, on a busy 2-core machine). Copies
that were set aside as duplicates (`cur/<id>:2,ST`) are not read: their original may still be
unacknowledged in `new/`, and must be announced again after a restart, not taken for a copy.

Bounded both ways: at most `REMEMBER` ids are kept (the least recently met forgotten first), and
a key is at most `MAX_KEY` characters. A copy of a mail more than `REMEMBER` mails old is
announced again; retries come within minutes, not after a thousand other mails.
"""

from __future__ import annotations

import logging
import re
from collections import OrderedDict

from maildrop import Maildir
from modules.email_server.decode import header_of

log = logging.getLogger(__name__)
REMEMBER = 1000
HEAD_LIMIT = 64 * 1024  # headers longer than this are spam or an attack: their Message-ID is lost
MAX_KEY = 998  # RFC 5322's line limit: a longer "Message-ID" is no id
_ANGLE = re.compile(r"<([^<>]+)>")
_JUNK = re.compile(r"[\s\x00-\x1f\x7f]")


def message_key(value: str) -> str:
    """A Message-ID header's value as a key: `<id-left@id-right>` with no white space, or ''.

    Folding, spaces and a comment around the id do not matter; the id itself is compared
    exactly (RFC 5322 gives no case rule that all mailers follow). Any text is fine: this
    never raises, and '' means "no Message-ID".
    """
    if not isinstance(value, str):
        return ""
    match = _ANGLE.search(value)
    inner = _JUNK.sub("", match.group(1) if match else value.replace("<", "").replace(">", ""))
    return f"<{inner}>" if inner and len(inner) <= MAX_KEY else ""


def message_key_of(raw: bytes) -> str:
    """The key of the Message-ID in a stored message's headers (the body is not parsed)."""
    return message_key(header_of(raw, "Message-ID"))


class MessageIds:
    """Message-ID key → Maildir id of the first mail that had it; at most `limit` entries."""

    def __init__(self, limit: int = REMEMBER) -> None:
        self.limit = max(1, int(limit))
        self._first: OrderedDict[str, str] = OrderedDict()

    def __len__(self) -> int:
        return len(self._first)

    def first(self, key: str) -> str | None:
        """The Maildir id that first had `key`, or None; a hit keeps the key remembered longer."""
        msg_id = self._first.get(key)
        if msg_id is not None:
            self._first.move_to_end(key)
        return msg_id

    def add(self, key: str, msg_id: str) -> None:
        """Remember that `msg_id` had `key` (the first mail with it stays the one remembered)."""
        if not key or key in self._first:
            return
        self._first[key] = msg_id
        while len(self._first) > self.limit:
            self._first.popitem(last=False)

    @classmethod
    def from_maildir(cls, maildir: Maildir, limit: int = REMEMBER) -> MessageIds:
        """The ids of the newest `limit` acknowledged mails (not the copies set aside)."""
        ids = cls(limit)
        for msg_id in maildir.cur_ids(trashed=False)[-ids.limit :]:
            try:
                raw = maildir.read(msg_id, HEAD_LIMIT)
            except (KeyError, OSError) as exc:  # removed meanwhile, or unreadable: not a copy source
                log.warning("cannot read acknowledged mail %s for its Message-ID: %s", msg_id, exc)
                continue
            ids.add(message_key_of(raw), msg_id)
        return ids
