"""Only known people sending as themselves give the robot jobs (issue #20): the real SMTP stub and
email server, strangers and forged senders refused into `.Refused`, never announced."""

from __future__ import annotations

import json
import smtplib
import threading
import time

import pytest

from modules.email_server.inbox import refused_folder
from tcx import keys, topics
from tcx.messages import MailDelivered
from tests.mail.conftest import box, send, stored, wait_alive
from tests.support import rhino, spawn, terminate, wait_until


class Heard:
    def __init__(self, bus, topic) -> None:
        self.items: list = []
        self.lock = threading.Lock()
        bus.on(topic, lambda m, _k: self._add(m))

    def _add(self, m) -> None:
        with self.lock:
            self.items.append(m)

    def all(self) -> list:
        with self.lock:
            return list(self.items)


def mail(sender: str, subject: str) -> str:
    head = f"From: {sender}\nTo: rhino@a-wing.local\nSubject: {subject}\n"
    return head + "\nBring the red letter to Jan's desk.\n"


@pytest.fixture(scope="module")
def server(stub, mail_env, bus):
    heard, status = Heard(bus, topics.MAIL), Heard(bus, topics.STATUS)
    proc = spawn("-m", "modules.email_server", env=mail_env)
    wait_alive(bus, ["email_server", "mail_stub"])
    yield proc, heard, status
    terminate(proc)


def test_strangers_and_forged_senders_are_refused_into_the_refused_folder_and_known_people_announced(
    server, mail_env, bus
):
    proc, heard, status = server
    rhino_box = box(mail_env, "rhino")
    # boss@example.com cannot even hand the stub a mail (only the domain may send through it) ...
    with pytest.raises(smtplib.SMTPSenderRefused):
        send(mail_env, mail("boss@example.com", "boss"), sender="boss@example.com")
    # ... but a mail another server delivered into the Maildir with that envelope is refused too
    boss = rhino_box.deliver(stored(mail("boss@example.com", "boss").encode(), "boss@example.com"))
    bus.publish(topics.MAIL_DELIVERED.key, MailDelivered("rhino", boss))
    send(mail_env, mail("boss@example.com", "boss as wolfram"), sender="wolfram@a-wing.local")
    send(mail_env, mail("Michael <michael@a-wing.local>", "forged"), sender="mallory@a-wing.local")
    send(mail_env, mail("q1@a-wing.local", "stranger"), sender="q1@a-wing.local")
    send(mail_env, mail("Michael <michael@a-wing.local>", "real"), sender="michael@a-wing.local")
    real = wait_until(lambda: [m for m in heard.all() if m.subject == "real"], 10.0, "the real mail")[0]
    assert real.sender == "michael@a-wing.local"
    refused = refused_folder(rhino_box, create=False)
    wait_until(lambda: len(refused.cur_ids()) == 4, 10.0, "four mails in .Refused")
    time.sleep(0.5)
    assert [m.subject for m in heard.all()] == ["real"]  # refused mail is never announced
    assert rhino_box.new_ids() == [real.id] and rhino_box.cur_ids() == []
    unacked = bus.call(keys.srv("email_server", "unacked"), {}).data["mails"]
    assert [m["id"] for m in unacked] == [real.id]
    assert bus.last(topics.LAST_MAIL).id == real.id
    wait_until(
        lambda: any(s.name == "email_server" and s.info.get("refused") == 4 for s in status.all()),
        5.0,
        "the refused count in the status",
    )

    listed = rhino("mail", "refused", "--json", env=mail_env)
    assert listed.returncode == 0, listed.stderr
    by_subject = {m["subject"]: m for m in json.loads(listed.stdout)}
    assert {s: m["reason"] for s, m in by_subject.items()} == {
        "boss": "boss@example.com is no person the robot knows",
        "boss as wolfram": "From: boss@example.com is not the envelope sender wolfram@a-wing.local",
        "forged": "From: michael@a-wing.local is not the envelope sender mallory@a-wing.local",
        "stranger": "q1@a-wing.local is no person the robot knows",
    }
    assert by_subject["forged"]["envelope"] == "<mallory@a-wing.local>"
    assert by_subject["forged"]["body"].strip() == "Bring the red letter to Jan's desk."  # nothing lost
    text = rhino("mail", "refused", env=mail_env).stdout
    assert "refused: q1@a-wing.local is no person the robot knows" in text

    assert bus.call(keys.srv("email_server", "ack"), {"id": real.id}).ok
    assert terminate(proc) < 2.0 and proc.returncode == 0
    log = proc.stderr.read()
    for reason in by_subject.values():
        (line,) = [x for x in log.splitlines() if reason["id"] in x]
        assert "WARNING" in line and reason["reason"] in line


def test_the_refused_verb_on_a_mailbox_without_refused_mail(mail_env):
    res = rhino("mail", "refused", "oleg", "--json", env=mail_env)
    assert res.returncode == 0 and json.loads(res.stdout) == []
    bad = rhino("mail", "refused", "bob@gmail.com", env=mail_env)
    assert bad.returncode == 2 and "not an address in a-wing.local" in bad.stderr
