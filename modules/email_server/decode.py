"""Mail bytes → the plain-text view the robot reads: sender, date, subject, body.

People write multipart mail, HTML-only mail, mail in Latin-1 that claims nothing, and attach
PDFs; a Maildir may even hold a file that is no mail at all. `decode_mail` takes any bytes and
never raises: it returns what it could read, and says in `notes` what it repaired or left out.
"""

from __future__ import annotations

import codecs
import email
import email.header
import email.utils
import re
from email import policy
from email.message import Message
from email.parser import BytesHeaderParser
from html.parser import HTMLParser
from typing import Any

_CONTROL = re.compile(r"[\x00-\x08\x0b-\x1f\x7f]")
_BLANK_LINE = re.compile(rb"\r?\n\r?\n")  # where the headers end
_BLOCK_TAGS = {
    "p",
    "div",
    "br",
    "li",
    "tr",
    "h1",
    "h2",
    "h3",
    "h4",
    "h5",
    "h6",
    "blockquote",
    "pre",
    "table",
    "ul",
    "ol",
}


def decode_mail(raw: bytes, msg_id: str = "", delivered_at: float | None = None) -> dict[str, Any]:
    """The fields of a `tcx.messages.Email` (without `t`) for the mail in `raw`."""
    notes: list[str] = []
    try:
        msg = email.message_from_bytes(raw, policy=policy.compat32)
        fields = _fields(msg, notes, delivered_at)
    except Exception as exc:  # any bytes must give a mail, not a crash
        notes.append(f"undecodable message: {type(exc).__name__}")
        fields = {
            "sender": "",
            "sender_name": "",
            "to": "",
            "subject": "",
            "body": "",
            "message_id": "",
            "in_reply_to": "",
            **_date(None, delivered_at, notes),
        }
    return {"id": msg_id, **fields, "notes": notes}


def header_of(raw: bytes, name: str) -> str:
    """One header of the mail in `raw`, decoded exactly as `decode_mail` decodes it, without
    parsing the body (for reading many stored mails' ids cheaply); '' if absent. Never raises."""
    blank = _BLANK_LINE.search(raw)
    try:
        head = raw[: blank.start() + 1] if blank else raw
        return _header(BytesHeaderParser(policy=policy.compat32).parsebytes(head), name)
    except Exception:  # any bytes: no header rather than a crash
        return ""


def _fields(msg: Message, notes: list[str], delivered_at: float | None) -> dict[str, Any]:
    name, sender = email.utils.parseaddr(_header(msg, "From"))
    if not sender:
        name, sender = email.utils.parseaddr(_header(msg, "Return-Path"))
        if sender:
            notes.append("no From header: used the envelope sender")
    refs = _header(msg, "References").split()
    in_reply_to = _header(msg, "In-Reply-To").strip() or (refs[-1] if refs else "")
    return {
        "sender": sender.lower(),
        "sender_name": name,
        "to": _header(msg, "To"),
        "subject": _header(msg, "Subject"),
        "body": _body(msg, notes),
        "message_id": _header(msg, "Message-ID").strip(),
        "in_reply_to": in_reply_to,
        **_date(_header(msg, "Date") or None, delivered_at, notes),
    }


def _header(msg: Message, name: str) -> str:
    """A header decoded to one line of text (RFC 2047 words, raw 8-bit bytes, bad charsets)."""
    value = msg.get(name)
    if value is None:
        return ""
    text = str(value).encode("utf-8", "surrogateescape").decode("utf-8", "replace")
    try:
        text = str(email.header.make_header(email.header.decode_header(text)))
    except Exception:  # a malformed encoded word: keep the raw text
        pass
    return _CONTROL.sub(" ", text.replace("\r", " ").replace("\n", " ")).strip()


def _date(value: str | None, delivered_at: float | None, notes: list[str]) -> dict[str, Any]:
    if value:
        try:
            dt = email.utils.parsedate_to_datetime(value)
            return {"date": value, "timestamp": dt.timestamp()}
        except (TypeError, ValueError, IndexError, OverflowError):
            notes.append(f"unreadable Date header {value[:40]!r}")
    if delivered_at is not None:
        notes.append("date taken from the delivery time")
        return {"date": email.utils.formatdate(delivered_at, localtime=True), "timestamp": delivered_at}
    return {"date": value or "", "timestamp": None}


def _body(msg: Message, notes: list[str]) -> str:
    """The first text/plain part; else the text of the first text/html part; else ''."""
    plain: str | None = None
    html: str | None = None
    for part in msg.walk():
        if part.is_multipart():
            continue
        ctype = part.get_content_type()
        disposition = str(part.get("Content-Disposition") or "").lower()
        if "attachment" in disposition or part.get_filename():
            notes.append(f"attachment left out ({ctype})")
            continue
        if ctype == "text/plain" and plain is None:
            plain = _text(part, notes)
        elif ctype == "text/html" and html is None:
            html = _text(part, notes)
        elif not ctype.startswith("text/"):
            notes.append(f"non-text part left out ({ctype})")
    if plain is not None:
        return plain
    if html is not None:
        notes.append("HTML-only mail: text taken from the HTML")
        return html_to_text(html)
    return ""


def _text(part: Message, notes: list[str]) -> str:
    payload = part.get_payload(decode=True)
    if not isinstance(payload, bytes):
        payload = str(part.get_payload() or "").encode("utf-8", "surrogateescape")
    declared = part.get_content_charset()
    charset = declared or "utf-8"
    try:
        codecs.lookup(charset)
    except LookupError:
        notes.append(f"unknown charset {charset[:30]!r}: read as UTF-8")
        charset = "utf-8"
    text = payload.decode(charset, "replace")
    if "\ufffd" in text:
        notes.append(f"bytes that are not {charset} replaced")
    return _CONTROL.sub("", text.replace("\r\n", "\n").replace("\r", "\n"))


class _HtmlText(HTMLParser):
    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.out: list[str] = []
        self._skip = 0

    def handle_starttag(self, tag: str, attrs: Any) -> None:
        if tag in ("script", "style", "head", "title"):
            self._skip += 1
        elif tag in _BLOCK_TAGS:
            self.out.append("\n")

    def handle_endtag(self, tag: str) -> None:
        if tag in ("script", "style", "head", "title"):
            self._skip = max(0, self._skip - 1)
        elif tag in _BLOCK_TAGS:
            self.out.append("\n")

    def handle_data(self, data: str) -> None:
        if not self._skip:
            self.out.append(data)


def html_to_text(html: str) -> str:
    """Visible text of an HTML body, one line per block element."""
    parser = _HtmlText()
    try:
        parser.feed(html)
        parser.close()
    except Exception:  # broken markup: keep what was read
        pass
    lines = (" ".join(line.split()) for line in "".join(parser.out).split("\n"))
    return "\n".join(line for line in lines if line)
