"""The SMTP side of the stub: aiosmtpd hooks that accept A-wing mail only and store it first.

Never an open relay: senders and recipients outside the domain are refused with 550 at MAIL
and RCPT time. The null sender `<>` (bounces, RFC 5321 4.5.5) is accepted: it cannot be
answered, but it can only reach local people. A message is answered 250 only after every
recipient's copy is durably in its Maildir; if storing fails the client gets 451 and keeps the
message (it may then deliver a recipient twice, never zero times).

One copy per person and transaction: `rhino`, `RHINO`, `rhino+x` all name the robot's Maildir
(`maildrop.person_of`), and a mail the robot finds twice would be two jobs. The first address
naming a person is the one in the copy's `Delivered-To`; later ones get 250 and are dropped.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from maildrop import Maildir, MaildirError, person_of

log = logging.getLogger(__name__)
MIB = 1024 * 1024
MAX_SIZE = 2 * MIB  # a 1 MB mail (even base64-encoded) fits; above this: 552
NULL_SENDER = "<>"  # how aiosmtpd hands over `MAIL FROM:<>`


class StubHandler:
    """aiosmtpd handler; `on_stored(person, id)` runs on aiosmtpd's thread after each store."""

    def __init__(self, root: Path, domain: str, on_stored: Callable[[str, str], None]) -> None:
        self.root, self.domain, self.on_stored = Path(root), domain, on_stored
        self.delivered = 0
        self.refused = 0

    async def handle_MAIL(
        self, server: Any, session: Any, envelope: Any, address: str, mail_options: list[str]
    ) -> str:
        if address.strip() != NULL_SENDER:
            try:
                person_of(address, self.domain)
            except MaildirError:
                self.refused += 1
                return f"550 5.7.1 sender {address or '<>'} refused: only {self.domain} may send here"
        envelope.mail_from = address
        envelope.mail_options.extend(mail_options)
        return "250 OK"

    async def handle_RCPT(
        self, server: Any, session: Any, envelope: Any, address: str, rcpt_options: list[str]
    ) -> str:
        try:
            person = person_of(address, self.domain)
        except MaildirError as exc:
            self.refused += 1
            return f"550 5.7.1 recipient refused (no relaying): {exc}"
        if person not in self._persons(envelope):  # a person named again gets no second copy
            envelope.rcpt_tos.append(address)
            envelope.rcpt_options.extend(rcpt_options)
        return "250 OK"

    async def handle_DATA(self, server: Any, session: Any, envelope: Any) -> str:
        content = envelope.original_content if envelope.original_content is not None else envelope.content
        if isinstance(content, str):
            content = content.encode("utf-8", "surrogateescape")
        body = content.replace(b"\r\n", b"\n")  # Maildir files use the local line ending
        sender = "" if envelope.mail_from.strip() == NULL_SENDER else envelope.mail_from
        stored: list[tuple[str, str]] = []
        try:
            for person, rcpt in self._persons(envelope).items():
                trace = f"Return-Path: <{sender}>\nDelivered-To: {rcpt}\n".encode("utf-8", "replace")
                stored.append((person, Maildir(self.root, person).deliver(trace + body)))
        except OSError as exc:
            log.error("cannot store a message for %s: %s", envelope.rcpt_tos, exc)
            return "451 4.3.0 cannot store the message now; try again later"
        self.delivered += len(stored)
        for person, msg_id in stored:
            self.on_stored(person, msg_id)
        return "250 2.0.0 stored"

    def _persons(self, envelope: Any) -> dict[str, str]:
        """The envelope's people, each with the first recipient address that named it."""
        persons: dict[str, str] = {}
        for rcpt in envelope.rcpt_tos:
            try:
                persons.setdefault(person_of(rcpt, self.domain), rcpt)
            except MaildirError:  # handle_RCPT checked every one; never lose the others over it
                log.warning("recipient %r is no longer an address in %s: not stored", rcpt, self.domain)
        return persons
