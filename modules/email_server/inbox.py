"""The robot's Maildir seen as a mail queue: which mails are new, unacknowledged, the last one.

A mail stays in `new/` until the controller acknowledges it; only then does it move to `cur/`
(Maildir flag S). So "unacknowledged" survives any restart: it is the contents of `new/`.
"""

from __future__ import annotations

from typing import Any

from modules.email_server.decode import decode_mail
from modules.mail_stub.maildir import Maildir, delivery_time

READ_LIMIT = 4 * 1024 * 1024  # the stub refuses more than 2 MiB; a hand-dropped giant file is cut


class Inbox:
    def __init__(self, maildir: Maildir) -> None:
        self.maildir = maildir
        self._seen: set[str] = set()  # ids returned by scan() in this process's life
        self._cache: dict[str, dict[str, Any]] = {}  # decoded unacknowledged mails

    def scan(self) -> list[dict[str, Any]]:
        """Unacknowledged mails not returned by an earlier scan, oldest first."""
        ids = self.maildir.new_ids()
        present = set(ids)
        for gone in set(self._cache) - present:  # acknowledged meanwhile
            del self._cache[gone]
        fresh = [i for i in ids if i not in self._seen]
        self._seen.update(fresh)
        return [self.get(i) for i in fresh if i in present]

    def unacked(self) -> list[dict[str, Any]]:
        return [self.get(i) for i in self.maildir.new_ids()]

    def get(self, msg_id: str) -> dict[str, Any]:
        """The decoded mail; `KeyError` if the Maildir has no such message."""
        mail = self._cache.get(msg_id)
        if mail is None:
            raw = self.maildir.read(msg_id, READ_LIMIT)
            mail = decode_mail(raw, msg_id, delivery_time(msg_id))
            if len(raw) == READ_LIMIT:
                mail["notes"].append(f"message cut at {READ_LIMIT} bytes")
            if self.maildir.is_new(msg_id):
                self._cache[msg_id] = mail
        return mail

    def ack(self, msg_id: str) -> bool:
        """Acknowledge durably; False if it was acknowledged before; `KeyError` if unknown."""
        moved = self.maildir.mark_seen(msg_id)
        self._cache.pop(msg_id, None)
        return moved

    def newest(self) -> dict[str, Any] | None:
        """The last mail delivered to the robot, acknowledged or not."""
        ids = sorted(
            self.maildir.new_ids() + self.maildir.cur_ids(), key=lambda i: (delivery_time(i) or 0.0, i)
        )
        return self.get(ids[-1]) if ids else None
