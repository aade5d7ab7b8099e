"""The robot's outgoing mail: compose a plain-text message and hand it to the SMTP stub."""

from __future__ import annotations

import smtplib
from email.message import EmailMessage
from email.utils import formatdate, make_msgid

MAX_BODY = 1024 * 1024


class SendError(RuntimeError):
    """The stub did not take the message (down, refused); the text says which and why."""


def compose(
    sender: str, to: str, subject: str, body: str, in_reply_to: str = "", domain: str = "a-wing.local"
) -> EmailMessage:
    """A mail from `sender`; `to` may be a bare person name ('michael' → michael@<domain>).

    Raises `ValueError` for arguments that cannot make a mail.
    """
    for name, value in (("to", to), ("subject", subject), ("body", body), ("in_reply_to", in_reply_to)):
        if not isinstance(value, str):
            raise ValueError(f"{name} must be a string")
    to = to.strip()
    if not to or any(c in to for c in " \r\n,;<>"):
        raise ValueError(f"to must be one address or person name, not {to!r}")
    if "@" not in to:
        to = f"{to}@{domain}"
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


def send(msg: EmailMessage, host: str, port: int, timeout: float = 5.0) -> None:
    """Deliver through the stub; raises `SendError` with the stub's answer."""
    try:
        with smtplib.SMTP(host, port, timeout=timeout) as smtp:
            smtp.send_message(msg)
    except smtplib.SMTPRecipientsRefused as exc:
        answers = "; ".join(
            f"{rcpt}: {code} {text.decode(errors='replace')}" for rcpt, (code, text) in exc.recipients.items()
        )
        raise SendError(f"the mail stub refused the recipient ({answers})") from None
    except smtplib.SMTPResponseException as exc:
        raise SendError(
            f"the mail stub refused the message: {exc.smtp_code} {exc.smtp_error.decode(errors='replace')}"
        ) from None
    except (OSError, smtplib.SMTPException) as exc:
        raise SendError(f"the mail stub on {host}:{port} is not reachable ({exc})") from None
