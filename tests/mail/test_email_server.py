"""The email server process against the real stub: NEW-EMAIL? / LAST-EMAIL, MIME of every
kind, acknowledgement, sending the robot's mail."""

from __future__ import annotations

import os
import threading
import time
from email.message import EmailMessage

import pytest

from modules.email_server.inbox import refused_folder
from tcx import keys, topics
from tcx.messages import Email, MailDelivered, MailSent
from tests.mail.conftest import box, send, stored, wait_alive
from tests.support import spawn, terminate, wait_until

SRV = {name: keys.srv("email_server", name) for name in ("ack", "unacked", "send")}


class Heard:
    def __init__(self, bus, key, cls):
        self.items: list = []
        self.lock = threading.Lock()
        bus.subscribe(key, cls, lambda m, _k: self._add(m))

    def _add(self, m) -> None:
        with self.lock:
            self.items.append(m)

    def wait(self, pred, what: str, timeout: float = 5.0):
        def found():
            with self.lock:
                return next((m for m in self.items if pred(m)), None)

        return wait_until(found, timeout, what)


@pytest.fixture(scope="module")
def server(stub, mail_env, bus):
    heard = Heard(bus, topics.MAIL.key, Email)
    sent = Heard(bus, topics.MAIL_SENT.key, MailSent)
    proc = spawn("-m", "modules.email_server", env=mail_env)
    wait_alive(bus, ["email_server", "mail_stub"])
    yield proc, heard, sent
    assert terminate(proc) < 2.0
    assert proc.returncode == 0


def mime(
    subject: str, body: str | None = None, html: str | None = None, charset: str = "utf-8"
) -> EmailMessage:
    msg = EmailMessage()
    msg["From"], msg["To"], msg["Subject"] = "Wolfram <wolfram@a-wing.local>", "rhino@a-wing.local", subject
    msg["Date"] = "Fri, 24 Oct 1997 12:03:57 +0200"
    if body is not None:
        msg.set_content(body, charset=charset)
    if html is not None:
        (msg.add_alternative if body is not None else msg.set_content)(html, subtype="html")
    return msg


def test_a_new_mail_is_announced_once_with_its_decoded_fields_and_latched(server, mail_env, bus):
    _, heard, _ = server
    send(
        mail_env, mime("Library book", "Could you please bring the yellow book to the library?\n").as_bytes()
    )
    mail = heard.wait(lambda m: m.subject == "Library book", "the announcement")
    assert (mail.sender, mail.sender_name, mail.date) == (
        "wolfram@a-wing.local",
        "Wolfram",
        "Fri, 24 Oct 1997 12:03:57 +0200",
    )
    assert (
        mail.body == "Could you please bring the yellow book to the library?\n"
        and mail.timestamp == 877687437.0
    )
    assert box(mail_env, "rhino").is_new(mail.id)
    wait_until(lambda: bus.last(topics.LAST_MAIL).id == mail.id, 3.0, "LAST-EMAIL")
    time.sleep(0.5)
    assert sum(m.id == mail.id for m in heard.items) == 1  # a pulse per mail, not per scan


@pytest.mark.parametrize(
    "name,msg,expected",
    [
        (
            "html-only",
            mime("html", html="<html><body><p>Bring the <b>red</b> letter to Jan.</p></body></html>"),
            "Bring the red letter to Jan.",
        ),
        ("multipart", mime("multi", "plain part", "<p>html part</p>"), "plain part"),
        ("latin-1", mime("latin", "Bring die grüne Mappe", charset="iso-8859-1"), "Bring die grüne Mappe"),
        ("empty", mime("empty", ""), ""),
        ("1 MB", mime("big", "x" * 99 + ("\n" + "x" * 99) * 10_000), "x" * 99),
    ],
)
def test_every_kind_of_mime_mail_is_announced_as_plain_text(server, mail_env, name, msg, expected):
    _, heard, _ = server
    send(mail_env, msg.as_bytes())
    mail = heard.wait(lambda m: m.subject == msg["Subject"], f"the {name} mail")
    assert mail.body.strip().startswith(expected)
    if name == "1 MB":
        assert len(mail.body) > 1_000_000


def test_binary_attachments_and_raw_8bit_mail(server, mail_env):
    _, heard, _ = server
    msg = mime("attached", "see the plan")
    msg.add_attachment(
        os.urandom(50_000), maintype="application", subtype="octet-stream", filename="plan.bin"
    )
    send(mail_env, msg.as_bytes())
    mail = heard.wait(lambda m: m.subject == "attached", "the mail with an attachment")
    assert mail.body.strip() == "see the plan" and any("attachment" in n for n in mail.notes)
    raw_8bit = b"From: jan@a-wing.local\r\nSubject: raw\r\n\r\nGr\xfc\xdfe \xff\xfe\r\n"
    send(mail_env, raw_8bit, "jan@a-wing.local")
    raw = heard.wait(lambda m: m.subject == "raw", "the raw 8-bit mail")
    assert raw.body.startswith("Gr\ufffd")


def test_a_file_that_is_no_mail_does_not_kill_the_server(server, mail_env, bus):
    proc, heard, _ = server
    rhino = box(mail_env, "rhino")
    # as if someone dropped garbage into the Maildir: no envelope sender, so it is refused and kept
    garbage = rhino.deliver(os.urandom(3000))
    bus.publish("rhino/mail_stub/delivered", MailDelivered("rhino", garbage))
    refused = refused_folder(rhino, create=False)
    wait_until(lambda: garbage in refused.cur_ids(), 5.0, "the garbage file in .Refused")
    # a known person's envelope and From, and garbage after them: announced
    msg_id = rhino.deliver(stored(b"From: wolfram@a-wing.local\n\n" + os.urandom(3000)))
    bus.publish("rhino/mail_stub/delivered", MailDelivered("rhino", msg_id))
    heard.wait(lambda m: m.id == msg_id, "the garbage body's announcement")
    bus.publish_raw("rhino/mail_stub/delivered", b"\x93not a message")
    assert bus.call(SRV["ack"], {"id": msg_id}).ok
    assert proc.poll() is None and not any(m.id == garbage for m in heard.items)


def test_acknowledge_and_list_the_unacknowledged(server, mail_env, bus):
    _, heard, _ = server
    send(mail_env, mime("to ack", "first").as_bytes())
    send(mail_env, mime("to keep", "second").as_bytes())
    a = heard.wait(lambda m: m.subject == "to ack", "the first mail")
    b = heard.wait(lambda m: m.subject == "to keep", "the second mail")
    reply = bus.call(SRV["ack"], {"id": a.id})
    assert reply.ok and reply.data == {"id": a.id, "acked": True, "already": False}
    assert bus.call(SRV["ack"], {"id": a.id}).data["already"] is True
    assert not box(mail_env, "rhino").is_new(a.id) and a.id in box(mail_env, "rhino").cur_ids()
    unacked = bus.call(SRV["unacked"], {})
    ids = [m["id"] for m in unacked.data["mails"]]
    assert b.id in ids and a.id not in ids
    assert next(m for m in unacked.data["mails"] if m["id"] == b.id)["body"].strip() == "second"
    heard.wait(lambda _m: sum(x.id == b.id for x in heard.items) >= 2, "the re-announcement on srv/unacked")
    for bad, error in (
        ({"id": "1.M1P1Q1.nowhere"}, "no mail"),
        ({"id": "../x"}, "not a Maildir"),
        ({"id": 3}, "string"),
        ({}, "missing"),
    ):
        reply = bus.call(SRV["ack"], bad)
        assert not reply.ok and error in reply.error


def test_sending_the_robots_mail(server, mail_env, bus):
    _, _, sent = server
    reply = bus.call(
        SRV["send"],
        {
            "to": "michael",
            "subject": "Your request",
            "body": "I will deliver the red letter.",
            "in_reply_to": "<q1@a-wing.local>",
        },
        timeout=5.0,
    )
    assert reply.ok, reply.error
    out = sent.wait(lambda m: m.message_id == reply.data["message_id"], "the sent notification")
    assert (out.to, out.subject, out.in_reply_to) == (
        "michael@a-wing.local",
        "Your request",
        "<q1@a-wing.local>",
    )
    assert out.body.strip() == "I will deliver the red letter."
    raw = [box(mail_env, "michael").read(i) for i in box(mail_env, "michael").new_ids()]
    assert any(reply.data["message_id"].encode() in r and b"From: rhino@a-wing.local" in r for r in raw)
    refused = bus.call(
        SRV["send"], {"to": "peters2@cs.uni-bonn.de", "subject": "x", "body": "x"}, timeout=5.0
    )
    assert not refused.ok and "refused" in refused.error and "550" in refused.error
    for bad in (
        {"to": "a, b", "body": "x"},
        {"to": "michael", "body": 3},
        {"body": "x"},
        {"to": "michael", "subject": "s", "body": "x" * 2_000_000},
    ):
        assert not bus.call(SRV["send"], bad).ok
