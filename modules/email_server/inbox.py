"""The robot's Maildir seen as a mail queue: which mails are new, unacknowledged, the last one.

A mail stays in `new/` until the controller acknowledges it; only then does it move to `cur/`
(Maildir flag S). So "unacknowledged" survives any restart: it is the contents of `new/`.

A copy of a mail the robot had already (same Message-ID, see `dedupe`) is no new mail: the
scan that finds it moves it to `cur/` as seen and trashed (`:2,ST`) without returning it, and
logs that once at INFO.

A mail from someone the robot takes no jobs from (`senders`: no envelope sender, a `From:`
that is not the envelope sender, a stranger) is no new mail either: the scan moves it out of
`new/` into the Maildir++ folder `.Refused` (`.Refused/cur/<id>:2,`, an `X-Rhino-Refused:
<reason>` header in front), logs that at WARNING with the reason and counts it; it is never
returned, listed as unacknowledged, or the newest mail. It is checked before its Message-ID is
looked at, so a refused mail's Message-ID is never remembered (a forged copy cannot silence the
real mail) and a refused copy of a real mail is refused, not merged.
"""

from __future__ import annotations

import logging
from typing import Any

from maildrop import Maildir, MaildirError, delivery_order, delivery_time
from modules.email_server.decode import decode_mail
from modules.email_server.dedupe import HEAD_LIMIT, REMEMBER, MessageIds, message_key
from modules.email_server.senders import Senders

log = logging.getLogger(__name__)
READ_LIMIT = 4 * 1024 * 1024  # the stub refuses more than 2 MiB; a hand-dropped giant file is cut
REFUSED = "Refused"  # the Maildir++ folder of refused mail
REASON_HEADER = "X-Rhino-Refused"


def refused_folder(maildir: Maildir, create: bool = True) -> Maildir:
    """The folder of `maildir`'s refused mail."""
    return Maildir(maildir.path.parent, maildir.person, create=create, folder=REFUSED)


class Inbox:
    def __init__(self, maildir: Maildir, senders: Senders, remember: int = REMEMBER) -> None:
        self.maildir = maildir
        self.senders = senders
        self.refused_box = refused_folder(maildir)
        self._seen: set[str] = set()  # ids in new/ that scan() has dealt with
        self._cache: dict[str, dict[str, Any]] = {}  # decoded unacknowledged mails
        self._quiet: set[str] = set()  # copies and refused mail that could not leave new/: never listed
        self._verdicts: dict[str, str | None] = {}  # id in new/ → why it is refused (None: accepted)
        self.message_ids = MessageIds.from_maildir(maildir, remember)
        self.duplicates = 0  # copies set aside in this process's life
        self.unreadable = 0  # mails that could not be read (retried at the next scan)
        self.refused = 0  # mails refused (`senders`) in this process's life

    def scan(self) -> list[dict[str, Any]]:
        """Unacknowledged mails not returned by an earlier scan, oldest first; copies of mail
        had before are set aside and refused mail is moved to `.Refused` instead of returned."""
        ids = self.maildir.new_ids()
        present = set(ids)
        for gone in set(self._cache) - present:  # acknowledged meanwhile
            del self._cache[gone]
        for gone in set(self._verdicts) - present:
            del self._verdicts[gone]
        self._seen &= present  # an acknowledged id never comes back to new/: keeps the set small
        self._quiet &= present
        fresh = [i for i in ids if i not in self._seen]
        self._seen.update(fresh)
        mails = []
        for msg_id in fresh:
            try:
                reason = self.refusal(msg_id)
                mail = self.get(msg_id) if reason is None else None
            except KeyError:  # gone between the listing and the read
                continue
            except OSError as exc:
                self.unreadable += 1
                self._seen.discard(msg_id)
                log.warning("cannot read mail %s (trying again at the next scan): %s", msg_id, exc)
                continue
            if reason is not None or mail is None:
                self._refuse(msg_id, reason or "refused")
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

    def refusal(self, msg_id: str) -> str | None:
        """Why the mail is no request (`senders`), or None; `KeyError` if unknown, `OSError`."""
        if msg_id in self._verdicts:
            return self._verdicts[msg_id]
        reason = self.senders.refusal_of(self.maildir.read(msg_id, HEAD_LIMIT))
        if self.maildir.is_new(msg_id):
            self._verdicts[msg_id] = reason
        return reason

    def _refuse(self, msg_id: str, reason: str) -> None:
        """Keep a refused mail in the folder of refused mail, out of anyone's way."""
        self.refused += 1
        self._cache.pop(msg_id, None)
        header = f"{REASON_HEADER}: {reason}\n".encode("utf-8", "replace")
        try:
            self.maildir.move_to(msg_id, self.refused_box, header)
        except (KeyError, OSError, MaildirError) as exc:
            self._quiet.add(msg_id)  # never listed; moved at the next start
            log.warning(
                "mail %s refused: %s; it stays in new/, unread (cannot move it: %s)", msg_id, reason, exc
            )
            return
        log.warning("mail %s refused: %s; kept in .%s", msg_id, reason, REFUSED)

    def unacked(self) -> list[dict[str, Any]]:
        """The unacknowledged mails (copies set aside and refused mail left out), oldest first."""
        mails = []
        for msg_id in self.maildir.new_ids():
            if msg_id not in self._quiet:
                try:
                    if self.refusal(msg_id) is None:  # refused: the next scan moves it away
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
        """The last mail delivered to the robot, acknowledged or not (copies set aside and refused
        mail left out)."""
        ids = sorted(self.maildir.new_ids() + self.maildir.cur_ids(trashed=False), key=delivery_order)
        for msg_id in reversed(ids):
            if msg_id not in self._quiet:
                try:
                    if self.refusal(msg_id) is None:
                        return self.get(msg_id)
                except (KeyError, OSError):
                    continue
        return None
