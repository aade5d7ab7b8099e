"""The SMTP stub against hostile envelopes: one copy per person, the null sender, private Maildirs.

This module starts its own stub with umask 0, so "private" cannot come from a kind umask.
"""

from __future__ import annotations

import os
import smtplib
import stat
import threading
import time
from pathlib import Path

import pytest

from tcx import keys
from tcx.messages import MailDelivered
from tests.mail.conftest import box, send, wait_alive, wait_listening
from tests.support import spawn, terminate, wait_until

MAIL = "From: wolfram@a-wing.local\nSubject: Library book\n\nCould you bring the book to the library?\n"
BOUNCE = (
    "From: MAILER-DAEMON@a-wing.local\nSubject: Undelivered Mail Returned to Sender\n\n"
    "This is the mail system: your mail could not be delivered.\n"
)


@pytest.fixture(scope="module")
def stub(router, mail_env):
    """Overrides conftest's stub: the same process, started with umask 0."""
    old = os.umask(0)
    try:
        proc = spawn("-m", "modules.mail_stub", env=mail_env)
    finally:
        os.umask(old)
    wait_listening(int(mail_env["RHINO_SMTP_PORT"]), proc)
    yield proc
    terminate(proc)


def _ids(env: dict[str, str], person: str) -> set[str]:
    new = Path(env["RHINO_RUN_DIR"]) / "mail" / person / "new"
    return {n for n in os.listdir(new) if not n.startswith(".")} if new.is_dir() else set()


def test_one_copy_per_person_however_many_addresses_name_them(stub, mail_env, bus):
    heard: list[MailDelivered] = []
    lock = threading.Lock()

    def on_delivered(m: MailDelivered, _k: str) -> None:
        with lock:
            heard.append(m)

    bus.subscribe("rhino/mail_stub/delivered", MailDelivered, on_delivered)
    wait_alive(bus, ["mail_stub"])
    # the subscription reaches the stub before this call's reply comes back
    assert bus.call(keys.srv("mail_stub", "params"), {}).ok
    rhino, michael = _ids(mail_env, "rhino"), _ids(mail_env, "michael")
    send(
        mail_env,
        MAIL,
        to=(
            "rhino@a-wing.local",
            "rhino@a-wing.local",
            "rhino+x@a-wing.local",
            "RHINO@A-WING.LOCAL",
            "Rhino+Tcx@A-Wing.Local",
            "michael@a-wing.local",
            "<michael+y@a-wing.local>",
        ),
    )
    (new,) = _ids(mail_env, "rhino") - rhino
    assert len(_ids(mail_env, "michael") - michael) == 1
    assert b"Delivered-To: rhino@a-wing.local\n" in box(mail_env, "rhino").read(new)  # the first address
    wait_until(lambda: any(h.id == new for h in heard), 3.0, "the delivered notification")
    time.sleep(0.3)
    with lock:
        assert [h.to for h in heard] == ["rhino", "michael"]


def test_the_null_sender_is_accepted_for_local_people_only(stub, mail_env):
    before = _ids(mail_env, "rhino")
    send(mail_env, BOUNCE, sender="")  # MAIL FROM:<>, as a bounce comes (RFC 5321 4.5.5)
    (new,) = _ids(mail_env, "rhino") - before
    raw = box(mail_env, "rhino").read(new)
    assert raw.startswith(b"Return-Path: <>\nDelivered-To: rhino@a-wing.local\n")
    assert raw.endswith(BOUNCE.encode())
    with pytest.raises(smtplib.SMTPRecipientsRefused) as refused:
        send(mail_env, BOUNCE, sender="", to=("someone@gmail.com",))
    assert refused.value.recipients["someone@gmail.com"][0] == 550
    with pytest.raises(smtplib.SMTPSenderRefused) as too_big:
        send(mail_env, BOUNCE + ("x" * 99 + "\n") * 22_000, sender="")
    assert too_big.value.smtp_code == 552
    with pytest.raises(smtplib.SMTPSenderRefused):
        send(mail_env, BOUNCE, sender="peters2@cs.uni-bonn.de")
    assert _ids(mail_env, "rhino") - before == {new}


def test_maildirs_are_private_whatever_the_umask(stub, mail_env):
    send(mail_env, MAIL, to=("oleg@a-wing.local",))  # a person nobody else created a Maildir for
    root = Path(mail_env["RHINO_RUN_DIR"]) / "mail"
    dirs = [root, root / "oleg", *(root / "oleg" / sub for sub in ("tmp", "new", "cur"))]
    assert {str(d): oct(stat.S_IMODE(d.stat().st_mode)) for d in dirs} == {str(d): "0o700" for d in dirs}
    files = list((root / "oleg" / "new").iterdir())
    assert files and {oct(stat.S_IMODE(f.stat().st_mode)) for f in files} == {"0o600"}
