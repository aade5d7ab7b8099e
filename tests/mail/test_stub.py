"""The SMTP stub process (aiosmtpd): A-wing mail only, stored durably before the 250."""

from __future__ import annotations

import smtplib
import socket
import threading
import time

import pytest

from tcx import keys
from tcx.messages import MailDelivered
from tests.mail.conftest import box, send, wait_alive, wait_listening
from tests.support import free_port, spawn, terminate, wait_until

MAIL = (
    "From: wolfram@a-wing.local\nTo: rhino@a-wing.local\n"
    "Subject: Library book\n\nCould you bring the book to the library?\n"
)


def test_mail_for_the_robot_is_in_its_maildir_when_the_stub_says_250(stub, mail_env, bus):
    heard: list[MailDelivered] = []
    bus.subscribe("rhino/mail_stub/delivered", MailDelivered, lambda m, _k: heard.append(m))
    wait_alive(bus, ["mail_stub"])
    # the subscription reaches the stub before this call's reply comes back
    assert bus.call(keys.srv("mail_stub", "params"), {}).ok
    before = set(box(mail_env, "rhino").new_ids())
    send(mail_env, MAIL)
    (new,) = set(box(mail_env, "rhino").new_ids()) - before  # stored before sendmail returned
    raw = box(mail_env, "rhino").read(new)
    assert raw.startswith(b"Return-Path: <wolfram@a-wing.local>\nDelivered-To: rhino@a-wing.local\n")
    assert raw.endswith(MAIL.encode())
    wait_until(lambda: any(h.id == new and h.to == "rhino" for h in heard), 3.0, "the delivered notification")


def test_every_recipient_gets_a_copy_and_plus_addresses_reach_the_person(stub, mail_env):
    send(mail_env, MAIL, to=("rhino+tcx@a-wing.local", "michael@a-wing.local"))
    assert box(mail_env, "michael").new_ids()
    assert any(
        b"Delivered-To: rhino+tcx@a-wing.local" in box(mail_env, "rhino").read(i)
        for i in box(mail_env, "rhino").new_ids()
    )


def test_never_an_open_relay(stub, mail_env):
    count = len(box(mail_env, "rhino").new_ids())
    with pytest.raises(smtplib.SMTPSenderRefused) as refused:
        send(mail_env, MAIL, sender="peters2@cs.uni-bonn.de")
    assert refused.value.smtp_code == 550
    with pytest.raises(smtplib.SMTPRecipientsRefused) as refused:
        send(mail_env, MAIL, to=("someone@gmail.com",))
    assert refused.value.recipients["someone@gmail.com"][0] == 550
    with pytest.raises(smtplib.SMTPRecipientsRefused):  # the null sender is fine, relaying is not
        send(mail_env, MAIL, sender="", to=("someone@gmail.com",))
    assert len(box(mail_env, "rhino").new_ids()) == count


def test_a_1_mb_mail_is_accepted_and_more_than_2_mib_refused_with_552(stub, mail_env):
    send(mail_env, MAIL + ("x" * 99 + "\n") * 10_000)  # 1 MB
    big = MAIL + ("x" * 99 + "\n") * 22_000
    with pytest.raises(smtplib.SMTPSenderRefused) as refused:  # the client announced its SIZE
        send(mail_env, big)
    assert refused.value.smtp_code == 552
    with smtplib.SMTP(
        "127.0.0.1", int(mail_env["RHINO_SMTP_PORT"]), timeout=10
    ) as smtp:  # no SIZE: refused after DATA
        smtp.ehlo()
        assert smtp.mail("wolfram@a-wing.local")[0] == 250 and smtp.rcpt("rhino@a-wing.local")[0] == 250
        code, _ = smtp.data(big)
    assert code == 552


def test_garbage_on_the_smtp_port_does_not_kill_the_stub(stub, mail_env):
    for junk in (
        b"\x00\xff" * 500 + b"\r\n",
        b"HELO\r\nMAIL FROM:<<<>>>\r\nRCPT TO:\r\nDATA\r\n.\r\n",
        b"x" * 20000 + b"\r\n",
    ):
        with socket.create_connection(("127.0.0.1", int(mail_env["RHINO_SMTP_PORT"])), 2) as s:
            s.sendall(junk)
            s.recv(100)
    send(mail_env, MAIL)
    assert stub.poll() is None


def test_a_second_stub_on_the_same_port_exits_with_a_clear_error(stub, mail_env):
    t0 = time.monotonic()
    other = spawn("-m", "modules.mail_stub", env=mail_env)
    assert other.wait(15) != 0
    assert time.monotonic() - t0 < 15 and "cannot listen" in other.stderr.read()


def test_sigterm_ends_the_stub_within_2_s(router, mail_env, tmp_path):
    env = {**mail_env, "RHINO_RUN_DIR": str(tmp_path), "RHINO_SMTP_PORT": str(free_port())}
    proc = spawn("-m", "modules.mail_stub", env=env)
    wait_listening(int(env["RHINO_SMTP_PORT"]), proc)
    client = threading.Thread(target=lambda: _idle_client(int(env["RHINO_SMTP_PORT"])), daemon=True)
    client.start()  # an open SMTP session must not hold the stub up
    time.sleep(0.2)
    assert terminate(proc) < 2.0


def _idle_client(port: int) -> None:
    try:
        with socket.create_connection(("127.0.0.1", port), 5) as s:
            s.sendall(b"EHLO x\r\n")
            s.recv(1000)
            time.sleep(5)
    except OSError:
        pass
