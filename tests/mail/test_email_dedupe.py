"""A mail stored twice (a client's retry, a list and a direct copy) is one request: the email
server announces a Message-ID once, also across its restart; mail without one is never merged."""

from __future__ import annotations

import logging
import threading
import time
from email.message import EmailMessage

from maildrop import Maildir
from modules.email_server.inbox import Inbox
from tcx import keys, topics
from tcx.messages import Email
from tests.mail.conftest import AWING, box, send, stored, wait_alive
from tests.support import spawn, terminate, wait_until


def mail(subject: str, message_id: str | None = None, body: str = "Bring the red letter to Jan.") -> bytes:
    msg = EmailMessage()
    msg["From"], msg["To"], msg["Subject"] = "wolfram@a-wing.local", "rhino@a-wing.local", subject
    if message_id is not None:
        msg["Message-ID"] = message_id
    msg.set_content(body)
    return msg.as_bytes()


def ids(mails: list[dict]) -> list[str]:
    return [m["id"] for m in mails]


# ---------------------------------------------------------------- the inbox, in this process
def test_a_repeated_message_id_is_not_announced_and_quietly_acknowledged(tmp_path, caplog):
    maildir = Maildir(tmp_path, "rhino")
    inbox = Inbox(maildir, AWING)
    a = maildir.deliver(stored(mail("first", "<q1@a-wing.local>")))
    assert ids(inbox.scan()) == [a]
    b = maildir.deliver(stored(mail("again", "<q1@a-wing.local>")))
    folded = b"From: jan@a-wing.local\nSubject: folded\nMessage-ID:\n  <q1@a-wing.local> \n\nx\n"
    c = maildir.deliver(stored(folded, "jan@a-wing.local"))
    with caplog.at_level(logging.INFO, logger="modules.email_server"):
        assert inbox.scan() == []
        assert inbox.scan() == []
    assert maildir.new_ids() == [a] and {b, c} <= set(maildir.cur_ids())
    for dup in (b, c):
        (record,) = [r for r in caplog.records if dup in r.getMessage()]
        assert record.levelno == logging.INFO
    assert ids(inbox.unacked()) == [a]
    assert inbox.newest()["id"] == a  # LAST-EMAIL is the request, not its echo


def test_mail_without_a_message_id_is_never_merged(tmp_path):
    maildir = Maildir(tmp_path, "rhino")
    inbox = Inbox(maildir, AWING)
    a, b = maildir.deliver(stored(mail("same"))), maildir.deliver(stored(mail("same")))
    c, d = maildir.deliver(stored(mail("empty", ""))), maildir.deliver(stored(mail("empty", "  ")))
    assert ids(inbox.scan()) == [a, b, c, d]


def test_the_memory_of_message_ids_survives_a_restart(tmp_path):
    maildir = Maildir(tmp_path, "rhino")
    a = maildir.deliver(stored(mail("first", "<q1@a-wing.local>")))
    first = Inbox(maildir, AWING)
    assert ids(first.scan()) == [a] and first.ack(a)
    maildir.deliver(stored(mail("retry", "<q1@a-wing.local>")))
    assert Inbox(maildir, AWING).scan() == []  # acknowledged before the restart: its copy stays quiet
    c = maildir.deliver(stored(mail("second", "<q2@a-wing.local>")))
    second = Inbox(maildir, AWING)
    assert ids(second.scan()) == [c]
    maildir.deliver(stored(mail("retry", "<q2@a-wing.local>")))
    assert second.scan() == []
    # killed before anyone acknowledged c: c is announced again, its quietly dropped copy is not
    assert ids(Inbox(maildir, AWING).scan()) == [c]


def test_the_memory_is_bounded(tmp_path):
    maildir = Maildir(tmp_path, "rhino")
    inbox = Inbox(maildir, AWING, remember=3)
    sent = [maildir.deliver(stored(mail(f"m{n}", f"<m{n}@a-wing.local>"))) for n in range(5)]
    assert ids(inbox.scan()) == sent
    assert len(inbox.message_ids) == 3
    for msg_id in sent:
        inbox.ack(msg_id)
    assert len(Inbox(maildir, AWING, remember=3).message_ids) == 3


# ---------------------------------------------------------------- the email server process
def test_the_email_server_announces_a_message_id_once_across_its_restart(stub, mail_env, bus):
    heard: list[Email] = []
    lock = threading.Lock()

    def on_mail(m: Email, _k: str) -> None:
        with lock:
            heard.append(m)

    def announced(subject: str) -> list[str]:
        """The ids of the announcements of mails with `subject`, in order (repeats included)."""
        with lock:
            return [m.id for m in heard if m.subject == subject]

    bus.on(topics.MAIL, on_mail)
    server = spawn("-m", "modules.email_server", env=mail_env)
    wait_alive(bus, ["email_server", "mail_stub"])
    raw = mail("Red letter", "<red-1@a-wing.local>")
    send(mail_env, raw)
    send(mail_env, raw)  # the client did not hear the 250 and sent it again
    send(mail_env, mail("marker"))
    (marker,) = wait_until(lambda: announced("marker"), 5.0, "the marker mail")
    (first,) = announced("Red letter")
    assert bus.call(keys.srv("email_server", "ack"), {"id": first}).ok
    unacked = bus.call(keys.srv("email_server", "unacked"), {}).data["mails"]
    assert [m["id"] for m in unacked] == [marker]
    assert terminate(server) < 2.0

    before = len(announced("marker"))
    again = spawn("-m", "modules.email_server", env=mail_env)
    wait_until(lambda: len(announced("marker")) > before, 20.0, "the unacknowledged marker after the restart")
    send(mail_env, raw)  # a third copy, after the restart
    send(mail_env, mail("marker"))  # no Message-ID: a mail of its own
    wait_until(lambda: len(set(announced("marker"))) == 2, 5.0, "the second marker mail")
    time.sleep(0.3)
    assert announced("Red letter") == [first]
    assert len(box(mail_env, "rhino").new_ids()) == 2  # the two markers
    assert terminate(again) < 2.0
