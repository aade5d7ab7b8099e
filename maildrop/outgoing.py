"""Outgoing mail: compose a plain-text message and hand it to the SMTP stub.

The robot's replies (`email_server`), `rhino mail send` and the scenario runner's mail all
go through here, so every mail gets the same checks (one recipient, one-line subject, a size
limit) and a fresh Message-ID, which the email server relies on to recognise a mail stored
twice.
"""

from __future__ import annotations

import smtplib
from email.message import EmailMessage
from email.utils import formatdate, make_msgid

from maildrop.config import DOMAIN, HOST, smtp_port

MAX_BODY = 1024 * 1024


class SendError(RuntimeError):
    """The stub did not take the message (down, refused); the text says which and why."""


def address_of(name: str, domain: str = DOMAIN) -> str:
    """An address from what people type: 'michael' -> 'michael@<domain>'; addresses unchanged."""
    name = name.strip()
    return name if "@" in name else f"{name}@{domain}"


def compose(
    sender: str, to: str, subject: str, body: str, in_reply_to: str = "", domain: str = DOMAIN
) -> EmailMessage:
    """A mail from `sender`; either may be a bare person name ('michael' → michael@<domain>).

    Raises `ValueError` for arguments that cannot make a mail.
    """
    for name, value in (
        ("sender", sender),
        ("to", to),
        ("subject", subject),
        ("body", body),
        ("in_reply_to", in_reply_to),
    ):
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string")
    to = to.strip()
    if not to or any(c in to for c in " \r\n,;<>"):
        raise ValueError(f"to must be one address or person name, not {to!r}")
    if not sender.strip():
        raise ValueError("sender must be an address or person name")
    to, sender = address_of(to, domain), address_of(sender, domain)
    if len(body.encode("utf-8")) > MAX_BODY:
        raise ValueError(f"body longer than {MAX_BODY} bytes")
    msg = EmailMessage()
    msg["From"] = sender
    msg["To"] = to
    msg["Subject"] = " ".join(subject.split())  # one line: no header injection
    msg["Date"] = formatdate(localtime=True)
    msg["Message-ID"] = make_msgid(domain=domain)
    reply_to = " ".join(in_reply_to.split())
    if reply_to:
        msg["In-Reply-To"] = reply_to
        msg["References"] = reply_to
    msg.set_content(body)
    return msg


def send(msg: EmailMessage, host: str = HOST, port: int = 0, timeout: float = 5.0) -> None:
    """Deliver through the stub (port 0: `smtp_port()`); raises `SendError` with its answer."""
    port = smtp_port(port)
    try:
        with smtplib.SMTP(host, port, timeout=timeout) as smtp:
            smtp.send_message(msg)
    except smtplib.SMTPRecipientsRefused as exc:
        answers = "; ".join(
            f"{rcpt}: {code} {text.decode(errors='replace')}" for rcpt, (code, text) in exc.recipients.items()
        )
        raise SendError(f"the mail stub refused the recipient ({answers})") from None
    except smtplib.SMTPResponseException as exc:
        error = exc.smtp_error
        text = error.decode(errors="replace") if isinstance(error, bytes) else str(error)
        raise SendError(f"the mail stub refused the message: {exc.smtp_code} {text}") from None
    except (OSError, smtplib.SMTPException) as exc:
        raise SendError(f"the mail stub on {host}:{port} is not reachable ({exc})") from None
