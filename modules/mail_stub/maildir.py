"""Maildir storage: the one implementation of the on-disk format that the SMTP stub writes,
the email server reads and acknowledges, and `rhino mail inbox` lists.

A message is written to `tmp/`, fsynced, renamed into `new/` and the directory fsynced, so
a message the stub has answered 250 for survives a crash of any process. Acknowledging
renames `new/<id>` to `cur/<id>:2,S` (the Maildir "seen" flag) the same durable way. The
unique name (the part before `:2,`) is the message's id for its whole life.
"""

from __future__ import annotations

import itertools
import os
import re
import socket
import time
from pathlib import Path

_SEQ = itertools.count(1)
_PERSON = re.compile(r"^[a-z0-9][a-z0-9._-]{0,63}$")
_ID = re.compile(r"^[A-Za-z0-9._-]{1,200}$")
INFO_SEEN = ":2,S"


class MaildirError(ValueError):
    """A person name or message id that cannot name a Maildir entry."""


def person_of(address: str, domain: str) -> str:
    """The Maildir folder of an address in `domain` ('Rhino+tcx@A-Wing.local' -> 'rhino').

    Raises `MaildirError` for other domains or names that are not safe folder names.
    """
    local, at, dom = address.strip().strip("<>").rpartition("@")
    if not at or dom.lower() != domain.lower():
        raise MaildirError(f"{address!r} is not an address in {domain}")
    person = local.split("+", 1)[0].lower()
    if not _PERSON.match(person) or ".." in person:
        raise MaildirError(f"{address!r}: {person!r} is not a valid mailbox name")
    return person


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Maildir:
    """One person's Maildir: `<root>/<person>/{tmp,new,cur}`."""

    def __init__(self, root: Path, person: str, create: bool = True) -> None:
        if not _PERSON.match(person) or ".." in person:
            raise MaildirError(f"{person!r} is not a valid mailbox name")
        self.person = person
        self.path = Path(root) / person
        self.tmp, self.new, self.cur = self.path / "tmp", self.path / "new", self.path / "cur"
        if create:
            for d in (self.tmp, self.new, self.cur):
                d.mkdir(parents=True, exist_ok=True)

    @property
    def exists(self) -> bool:
        return self.new.is_dir() and self.cur.is_dir()

    # ------------------------------------------------------------------ writing
    def deliver(self, data: bytes) -> str:
        """Store `data` durably in `new/`; returns the message id."""
        now = time.time()
        host = re.sub(r"[^A-Za-z0-9-]", "-", socket.gethostname()) or "localhost"
        uid = f"{int(now)}.M{int(now * 1e6) % 1_000_000:06d}P{os.getpid()}Q{next(_SEQ)}.{host}"
        tmp = self.tmp / uid
        with open(tmp, "xb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.rename(tmp, self.new / uid)
        _fsync_dir(self.new)
        return uid

    def mark_seen(self, msg_id: str) -> bool:
        """Move a message from `new/` to `cur/` with the S flag; False if it was there already.

        Raises `KeyError` for an id that is in neither folder.
        """
        src = self._find(self.new, msg_id)
        if src is None:
            if self._find(self.cur, msg_id) is not None:
                return False
            raise KeyError(msg_id)
        os.rename(src, self.cur / (msg_id + INFO_SEEN))
        _fsync_dir(self.cur)
        _fsync_dir(self.new)
        return True

    # ------------------------------------------------------------------ reading
    def new_ids(self) -> list[str]:
        return self._ids(self.new)

    def cur_ids(self) -> list[str]:
        return self._ids(self.cur)

    def read(self, msg_id: str, limit: int | None = None) -> bytes:
        """The message's bytes (at most `limit`), from `new/` or `cur/`; `KeyError` if unknown."""
        path = self._find(self.new, msg_id) or self._find(self.cur, msg_id)
        if path is None:
            raise KeyError(msg_id)
        with open(path, "rb") as fh:
            return fh.read() if limit is None else fh.read(limit)

    def is_new(self, msg_id: str) -> bool:
        return self._find(self.new, msg_id) is not None

    def _ids(self, folder: Path) -> list[str]:
        try:
            names = [n for n in os.listdir(folder) if not n.startswith(".")]
        except FileNotFoundError:
            return []
        return sorted(
            {n.split(":", 1)[0] for n in names if _ID.match(n.split(":", 1)[0])}, key=_delivery_order
        )

    @staticmethod
    def _find(folder: Path, msg_id: str) -> Path | None:
        if not _ID.match(msg_id):
            raise MaildirError(f"{msg_id!r} is not a Maildir message id")
        plain = folder / msg_id
        if plain.exists():
            return plain
        try:
            for name in os.listdir(folder):
                if name.split(":", 1)[0] == msg_id:
                    return folder / name
        except FileNotFoundError:
            pass
        return None


def _delivery_order(msg_id: str) -> tuple[int, str]:
    """Maildir names start with the delivery time in seconds: sort by it, then by name."""
    head = msg_id.split(".", 1)[0]
    return (int(head) if head.isdigit() else 0, msg_id)


def delivery_time(msg_id: str) -> float | None:
    """Epoch seconds at which the stub stored the message (from its Maildir name)."""
    head, _, rest = msg_id.partition(".")
    if not head.isdigit():
        return None
    micro = re.match(r"M(\d{6})", rest)
    return int(head) + (int(micro.group(1)) / 1e6 if micro else 0.0)
