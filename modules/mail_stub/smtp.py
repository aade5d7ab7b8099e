"""The SMTP side of the stub: aiosmtpd hooks that accept A-wing mail only and store it first.

Never an open relay: senders and recipients outside the domain are refused with 550 at MAIL
and RCPT time. A message is answered 250 only after every recipient's copy is durably in its
Maildir; if storing fails the client gets 451 and keeps the message (it may then deliver a
recipient twice, never zero times).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

from modules.mail_stub.maildir import Maildir, MaildirError, person_of

log = logging.getLogger(__name__)
MIB = 1024 * 1024
MAX_SIZE = 2 * MIB  # a 1 MB mail (even base64-encoded) fits; above this: 552


class StubHandler:
    """aiosmtpd handler; `on_stored(person, id)` runs on aiosmtpd's thread after each store."""

    def __init__(self, root: Path, domain: str, on_stored: Callable[[str, str], None]) -> None:
        self.root, self.domain, self.on_stored = Path(root), domain, on_stored
        self.delivered = 0
        self.refused = 0

    async def handle_MAIL(
        self, server: Any, session: Any, envelope: Any, address: str, mail_options: list[str]
    ) -> str:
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
            person_of(address, self.domain)
        except MaildirError as exc:
            self.refused += 1
            return f"550 5.7.1 recipient refused (no relaying): {exc}"
        envelope.rcpt_tos.append(address)
        envelope.rcpt_options.extend(rcpt_options)
        return "250 OK"

    async def handle_DATA(self, server: Any, session: Any, envelope: Any) -> str:
        content = envelope.original_content if envelope.original_content is not None else envelope.content
        if isinstance(content, str):
            content = content.encode("utf-8", "surrogateescape")
        body = content.replace(b"\r\n", b"\n")  # Maildir files use the local line ending
        stored: list[tuple[str, str]] = []
        try:
            for rcpt in envelope.rcpt_tos:
                person = person_of(rcpt, self.domain)
                trace = f"Return-Path: <{envelope.mail_from}>\nDelivered-To: {rcpt}\n".encode(
                    "utf-8", "replace"
                )
                stored.append((person, Maildir(self.root, person).deliver(trace + body)))
        except OSError as exc:
            log.error("cannot store a message for %s: %s", envelope.rcpt_tos, exc)
            return "451 4.3.0 cannot store the message now; try again later"
        self.delivered += len(stored)
        for person, msg_id in stored:
            self.on_stored(person, msg_id)
        return "250 2.0.0 stored"
