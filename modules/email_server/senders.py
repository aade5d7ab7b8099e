"""Who may give the robot a job by mail: the sender check of the email server (issue #20).

The stub takes mail from anyone who can reach its port and names a local sender (SMTP has no
authentication here), and a mail's `From:` is text its writer chose. A mail that became a job
because it says `From: boss@example.com` would let anyone have the robot carry things around
in the name of anyone. So a mail is a request only if

(a) it has an envelope sender: the `Return-Path` the stub writes at the top of every stored
    copy (the topmost one counts; a writer may add his own below it). No `Return-Path`, or the
    null sender `<>` of a bounce: refused (mail dropped into the Maildir by hand has none);
(b) the address of `From:` equals the envelope sender, case-insensitively, both read with
    `email.utils.parseaddr` (a display name is fine, a second address is not the sender);
(c) the sender is someone the robot knows: the address of a person of the map
    (`SatdMap.people[*].mail`, exactly: `wolfram+x@a-wing.local` is not Wolfram). A map with no
    people (the museum: visitors, unknown in advance, ask for tours by mail) knows its mail
    domain instead: any valid address of the map's domain but the robot's own.

It is no authentication (the stub lets anyone of the domain send as anyone of it), but it is
the rule a mail server's users would expect: a stranger's or a forged mail is no job.
`refusal` is plain text in, one line out: the reason, or None for a mail that is accepted.
"""

from __future__ import annotations

import email.utils
from dataclasses import dataclass

from maildrop import MaildirError, person_of
from maps.satd import SatdMap
from modules.email_server.decode import header_of

SHOWN = 100  # characters of an address in a reason: a reason is one short line


@dataclass(frozen=True)
class Senders:
    """Whom a map's robot takes jobs from: its people's addresses, or (none) its mail domain."""

    people: frozenset[str]  # lower-case addresses
    domain: str
    robot: str = ""  # the robot's own address: never a sender of jobs

    @classmethod
    def of_map(cls, satd: SatdMap) -> Senders:
        return cls(
            frozenset(p.mail.lower() for p in satd.people.values()),
            satd.mail_domain.lower(),
            satd.robot_mail.lower(),
        )

    def refusal(self, from_header: str | None, return_path: str | None) -> str | None:
        return refusal(from_header, return_path, self)

    def refusal_of(self, raw: bytes) -> str | None:
        """The reason a stored message (its bytes; the headers are enough) is no request, or None."""
        return refusal(header_of(raw, "From") or None, header_of(raw, "Return-Path") or None, self)


def _address(header: str) -> str:
    _name, address = email.utils.parseaddr(header)
    return address.strip().lower()


def _show(address: str) -> str:
    return address if len(address) <= SHOWN else address[:SHOWN] + "..."


def refusal(from_header: str | None, return_path: str | None, senders: Senders) -> str | None:
    """Why a mail with these `From:` and `Return-Path` header values is no request, or None.

    None (a header missing) and '' are alike. Never raises, whatever the text.
    """
    if not return_path or not return_path.strip():
        return "no envelope sender (Return-Path)"
    envelope = _address(return_path)
    if not envelope:
        return "the null envelope sender <> (a bounce)"
    sender = _address(from_header or "")
    if not sender:
        return f"no From: address (the envelope sender is {_show(envelope)})"
    if sender != envelope:
        return f"From: {_show(sender)} is not the envelope sender {_show(envelope)}"
    if senders.people:
        if sender not in senders.people:
            return f"{_show(sender)} is no person the robot knows"
        return None
    if sender == senders.robot:
        return f"{_show(sender)} is the robot's own address"
    try:
        person_of(sender, senders.domain)
    except MaildirError:
        return f"{_show(sender)} is no address of {senders.domain}"
    return None
