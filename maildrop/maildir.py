"""Maildir storage: the one implementation of the on-disk format that the SMTP stub writes,
the email server reads and acknowledges, and `rhino mail inbox` lists.

A message is written to `tmp/`, fsynced, renamed into `new/` and the directory fsynced, so
a message the stub has answered 250 for survives a crash of any process. Acknowledging
renames `new/<id>` to `cur/<id>:2,S` (the Maildir "seen" flag) the same durable way. The
unique name (the part before `:2,`) is the message's id for its whole life. A message that is
acknowledged without being anyone's business (the email server's duplicates) gets `:2,ST`
(seen, trashed), so readers can tell it from mail that was read.

A Maildir may have sub-folders in the Maildir++ way: `<person>/.<Folder>/{tmp,new,cur}`
(`Maildir(root, person, folder="Refused")`), which a mail client shows as folders and which
the folders of the Maildir itself never list. `move_to` puts a message of `new/` into one,
with a trace header in front (the email server's refused mail: `.Refused/cur/<id>:2,`).

Mail is private: every Maildir directory and the mail root are 0700 and every message file is
0600, set explicitly rather than left to the process umask (a supervisor's or shell's umask is
often 022, which would make everyone's mail world-readable).
"""

from __future__ import annotations

import itertools
import os
import re
import shutil
import socket
import stat
import time
from pathlib import Path

_SEQ = itertools.count(1)
_PERSON = re.compile(r"[a-z0-9][a-z0-9._-]{0,63}")  # always fullmatch: `$` would let "rhino\n" in
_ID = re.compile(r"[A-Za-z0-9._-]{1,200}")
_FOLDER = re.compile(r"[A-Za-z0-9][A-Za-z0-9_-]{0,63}")  # a sub-folder: no dots, so never `..`
INFO_NONE = ":2,"  # moved out of new/, flagged nothing: not read
INFO_SEEN = ":2,S"
INFO_TRASHED = ":2,ST"
DIR_MODE = 0o700
FILE_MODE = 0o600


class MaildirError(ValueError):
    """A person name or message id that cannot name a Maildir entry."""


def person_of(address: str, domain: str) -> str:
    """The Maildir folder of an address in `domain` ('Rhino+tcx@A-Wing.local' -> 'rhino').

    Every spelling of one person's address (case, `+subaddress`, angle brackets) gives the same
    folder: the stub stores one copy per folder, so a mail is one mail however it was addressed.
    Raises `MaildirError` (and nothing else) for other domains, names that are not safe folder
    names, and addresses with control characters or spaces anywhere (they would end up in the
    stored message's `Delivered-To` header).
    """
    if not isinstance(address, str):
        raise MaildirError(f"{address!r} is not an address")
    text = address.strip()
    if any(c.isspace() or not c.isprintable() for c in text):
        raise MaildirError(f"{address!r} contains control characters or spaces")
    local, at, dom = text.strip("<>").rpartition("@")
    if not at or dom.lower() != domain.lower():
        raise MaildirError(f"{address!r} is not an address in {domain}")
    person = local.split("+", 1)[0].lower()
    if not _PERSON.fullmatch(person) or ".." in person:
        raise MaildirError(f"{address!r}: {person!r} is not a valid mailbox name")
    return person


def _private_dir(path: Path) -> None:
    """`path` as a directory with mode 0700: created so, or tightened if it already existed."""
    try:
        path.mkdir(mode=DIR_MODE)
    except FileExistsError:
        pass
    st = path.stat()
    if not stat.S_ISDIR(st.st_mode):
        raise NotADirectoryError(f"{path} is not a directory")
    if stat.S_IMODE(st.st_mode) != DIR_MODE:  # the umask took bits away, or an older run made it
        os.chmod(path, DIR_MODE)


def make_root(root: Path) -> Path:
    """Create the mail root (mode 0700; its parents as usual) and return it.

    The root is private too: the people's folder names alone say who gets mail.
    """
    root = Path(root)
    root.parent.mkdir(parents=True, exist_ok=True)
    _private_dir(root)
    return root


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY | os.O_DIRECTORY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class Maildir:
    """One person's Maildir: `<root>/<person>/{tmp,new,cur}`; with `folder`, its Maildir++
    sub-folder `<root>/<person>/.<folder>/{tmp,new,cur}`."""

    def __init__(self, root: Path, person: str, create: bool = True, folder: str = "") -> None:
        if not isinstance(person, str) or not _PERSON.fullmatch(person) or ".." in person:
            raise MaildirError(f"{person!r} is not a valid mailbox name")
        if folder and (not isinstance(folder, str) or not _FOLDER.fullmatch(folder)):
            raise MaildirError(f"{folder!r} is not a valid folder name")
        self.person, self.folder = person, folder
        top = Path(root) / person
        self.path = top / f".{folder}" if folder else top
        self.tmp, self.new, self.cur = self.path / "tmp", self.path / "new", self.path / "cur"
        if create:
            make_root(Path(root))
            for d in (top, self.path, self.tmp, self.new, self.cur):
                _private_dir(d)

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
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, FILE_MODE)
        with os.fdopen(fd, "wb") as fh:
            os.fchmod(fh.fileno(), FILE_MODE)  # the umask may have taken the owner's bits away
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.rename(tmp, self.new / uid)
        _fsync_dir(self.new)
        return uid

    def mark_seen(self, msg_id: str, trashed: bool = False) -> bool:
        """Move a message from `new/` to `cur/` with the S flag (and T if `trashed`: acknowledged
        without being read, e.g. a duplicate); False if it was in `cur/` already.

        Raises `KeyError` for an id that is in neither folder.
        """
        src = self._find(self.new, msg_id)
        if src is None:
            if self._find(self.cur, msg_id) is not None:
                return False
            raise KeyError(msg_id)
        os.rename(src, self.cur / (msg_id + (INFO_TRASHED if trashed else INFO_SEEN)))
        _fsync_dir(self.cur)
        _fsync_dir(self.new)
        return True

    def move_to(self, msg_id: str, dest: Maildir, header: bytes = b"") -> bool:
        """Move a message from `new/` to `dest`'s `cur/` as `<id>:2,` (unflagged: nobody read it),
        with `header` (whole header lines) in front; False if it is there already.

        Durable, and never losing the message: the copy is fsynced in `dest` before the original
        goes, and a crash between the two leaves both, the second move then replacing the first
        copy (same name). Raises `KeyError` for an id in neither place.
        """
        src = self._find(self.new, msg_id)
        if src is None:
            if dest._find(dest.cur, msg_id) is not None:
                return False
            raise KeyError(msg_id)
        tmp = dest.tmp / msg_id
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC | os.O_NOFOLLOW, FILE_MODE)
        with os.fdopen(fd, "wb") as out, open(src, "rb") as original:
            os.fchmod(out.fileno(), FILE_MODE)
            out.write(header)
            shutil.copyfileobj(original, out)
            out.flush()
            os.fsync(out.fileno())
        os.rename(tmp, dest.cur / (msg_id + INFO_NONE))
        _fsync_dir(dest.cur)
        os.unlink(src)
        _fsync_dir(self.new)
        return True

    # ------------------------------------------------------------------ reading
    def new_ids(self) -> list[str]:
        return self._ids(self.new)

    def cur_ids(self, trashed: bool = True) -> list[str]:
        """Acknowledged messages in delivery order; without the trashed ones if not `trashed`."""
        return self._ids(self.cur, keep_trashed=trashed)

    def read(self, msg_id: str, limit: int | None = None) -> bytes:
        """The message's bytes (at most `limit`), from `new/` or `cur/`; `KeyError` if unknown."""
        path = self._find(self.new, msg_id) or self._find(self.cur, msg_id)
        if path is None:
            raise KeyError(msg_id)
        with open(path, "rb") as fh:
            return fh.read() if limit is None else fh.read(limit)

    def is_new(self, msg_id: str) -> bool:
        return self._find(self.new, msg_id) is not None

    def _ids(self, folder: Path, keep_trashed: bool = True) -> list[str]:
        try:
            names = [n for n in os.listdir(folder) if not n.startswith(".")]
        except FileNotFoundError:
            return []
        ids = set()
        for name in names:
            msg_id, _, info = name.partition(":")
            if _ID.fullmatch(msg_id) and (keep_trashed or not _is_trashed(info)):
                ids.add(msg_id)
        return sorted(ids, key=delivery_order)

    @staticmethod
    def _find(folder: Path, msg_id: str) -> Path | None:
        if not isinstance(msg_id, str) or not _ID.fullmatch(msg_id):
            raise MaildirError(f"{msg_id!r} is not a Maildir message id")
        for name in (msg_id, msg_id + INFO_SEEN, msg_id + INFO_TRASHED, msg_id + INFO_NONE):  # written here
            if (folder / name).exists():
                return folder / name
        try:  # flags another Maildir reader set
            for name in os.listdir(folder):
                if name.split(":", 1)[0] == msg_id:
                    return folder / name
        except FileNotFoundError:
            pass
        return None


def _is_trashed(info: str) -> bool:
    """Maildir info `2,<flags>`: whether the flags include T."""
    return info.startswith("2,") and "T" in info[2:]


def delivery_order(msg_id: str) -> tuple[float, str]:
    """Sort key for message ids: the delivery time their name starts with, then the name."""
    return (delivery_time(msg_id) or 0.0, msg_id)


def delivery_time(msg_id: str) -> float | None:
    """Epoch seconds at which the stub stored the message (from its Maildir name)."""
    head, _, rest = msg_id.partition(".")
    if not head.isdigit():
        return None
    micro = re.match(r"M(\d{6})", rest)
    return int(head) + (int(micro.group(1)) / 1e6 if micro else 0.0)
