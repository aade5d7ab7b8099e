"""Kill the email server between the stub's 250 and the acknowledgement: the mail is
announced again after the restart, and once acknowledged never again."""

from __future__ import annotations

import signal
import threading
import time

from tcx import keys, topics
from tcx.messages import Email
from tests.mail.conftest import box, send, wait_alive
from tests.support import spawn, terminate, wait_until

MSG = "From: librarian@a-wing.local\nSubject: Absence\n\nI will be out of the library for 45 minutes\n"


def test_unacknowledged_mail_survives_a_crash_and_acknowledged_mail_stays_quiet(stub, mail_env, bus):
    heard: list[Email] = []
    lock = threading.Lock()

    def on_mail(m: Email, _k: str) -> None:
        with lock:
            heard.append(m)

    def announced(msg_id: str) -> int:
        with lock:
            return sum(m.id == msg_id for m in heard)

    bus.on(topics.MAIL, on_mail)
    first = spawn("-m", "modules.email_server", env=mail_env)
    wait_alive(bus, ["email_server"])
    send(mail_env, MSG, sender="librarian@a-wing.local")  # 250: the mail is in the Maildir
    (msg_id,) = box(mail_env, "rhino").new_ids()
    wait_until(lambda: announced(msg_id) == 1, 5.0, "the first announcement")

    first.send_signal(signal.SIGKILL)  # dies before anyone acknowledged
    first.wait(5)
    wait_until(
        lambda: "email_server" not in bus.alive_modules(0.2), 5.0, "the killed server's token to vanish"
    )
    second = spawn("-m", "modules.email_server", env=mail_env)
    wait_until(lambda: announced(msg_id) == 2, 20.0, "the announcement after the restart")
    assert [m.body for m in heard if m.id == msg_id][
        -1
    ].strip() == "I will be out of the library for 45 minutes"
    assert bus.call(keys.srv("email_server", "ack"), {"id": msg_id}).ok
    assert terminate(second) < 2.0 and second.returncode == 0

    third = spawn("-m", "modules.email_server", env=mail_env)
    wait_alive(bus, ["email_server"])
    assert bus.call(keys.srv("email_server", "unacked"), {}).data["mails"] == []
    time.sleep(1.0)  # the start-up scan and a listener match have happened by now
    assert announced(msg_id) == 2
    assert terminate(third) < 2.0
