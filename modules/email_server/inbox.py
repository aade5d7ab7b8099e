"""The robot's Maildir seen as a mail queue: which mails are new, unacknowledged, the last one.

A mail stays in `new/` until the controller acknowledges it; only then does it move to `cur/`
(Maildir flag S). So "unacknowledged" survives any restart: it is the contents of `new/`.

A copy of a mail the robot had already (same Message-ID, see `dedupe`) is no new mail: the
scan that finds it moves it to `cur/` as seen and trashed (`:2,ST`) without returning it, and
logs that once at INFO.
"""

from __future__ import annotations

import logging
from typing import Any

from maildrop import Maildir, delivery_order, delivery_time
from modules.email_server.decode import decode_mail
from modules.email_server.dedupe import REMEMBER, MessageIds, message_key

log = logging.getLogger(__name__)
READ_LIMIT = 4 * 1024 * 1024  # the stub refuses more than 2 MiB; a hand-dropped giant file is cut


class Inbox:
    def __init__(self, maildir: Maildir, remember: int = REMEMBER) -> None:
        self.maildir = maildir
        self._seen: set[str] = set()  # ids in new/ that scan() has dealt with
        self._cache: dict[str, dict[str, Any]] = {}  # decoded unacknowledged mails
        self._quiet: set[str] = set()  # copies that could not be moved out of new/: never listed
        self.message_ids = MessageIds.from_maildir(maildir, remember)
        self.duplicates = 0  # copies set aside in this process's life
        self.unreadable = 0  # mails that could not be read (retried at the next scan)

    def scan(self) -> list[dict[str, Any]]:
        """Unacknowledged mails not returned by an earlier scan, oldest first; copies of mail
        had before are set aside instead of returned."""
        ids = self.maildir.new_ids()
        present = set(ids)
        for gone in set(self._cache) - present:  # acknowledged meanwhile
            del self._cache[gone]
        self._seen &= present  # an acknowledged id never comes back to new/: keeps the set small
        self._quiet &= present
        fresh = [i for i in ids if i not in self._seen]
        self._seen.update(fresh)
        mails = []
        for msg_id in fresh:
            try:
                mail = self.get(msg_id)
            except KeyError:  # gone between the listing and the read
                continue
            except OSError as exc:
                self.unreadable += 1
                self._seen.discard(msg_id)
                log.warning("cannot read mail %s (trying again at the next scan): %s", msg_id, exc)
                continue
            key = message_key(mail["message_id"])
            first = self.message_ids.first(key) if key else None
            if first is not None and first != msg_id:
                self._set_aside(msg_id, key, first)
                continue
            self.message_ids.add(key, msg_id)
            mails.append(mail)
        return mails

    def _set_aside(self, msg_id: str, key: str, first: str) -> None:
        """Acknowledge a copy of mail `first` without anyone reading it."""
        self.duplicates += 1
        self._cache.pop(msg_id, None)
        try:
            self.maildir.mark_seen(msg_id, trashed=True)
        except (KeyError, OSError) as exc:
            self._quiet.add(msg_id)
            log.warning("cannot move the copy %s out of new/: %s", msg_id, exc)
        log.info(
            "mail %s has the Message-ID %s of mail %s: a copy, acknowledged without announcing it",
            msg_id,
            key[:120],
            first,
        )

    def unacked(self) -> list[dict[str, Any]]:
        """The unacknowledged mails (copies set aside left out), oldest first."""
        mails = []
        for msg_id in self.maildir.new_ids():
            if msg_id not in self._quiet:
                try:
                    mails.append(self.get(msg_id))
                except (KeyError, OSError):  # gone meanwhile; unreadable: scan() reports it
                    continue
        return mails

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
        """The last mail delivered to the robot, acknowledged or not (copies set aside left out)."""
        ids = sorted(self.maildir.new_ids() + self.maildir.cur_ids(trashed=False), key=delivery_order)
        for msg_id in reversed(ids):
            if msg_id not in self._quiet:
                try:
                    return self.get(msg_id)
                except (KeyError, OSError):
                    continue
        return None
