"""Jobs by mail on the whole system, and nothing lost or done twice when the mail servers die.

`rhino up` starts everything under supervisord (SMTP stub, email_server, nl_server, SRC, HLI,
world); the jobs go in by SMTP to the stub. The kills fall between the stub's 250 and the
SRC's acknowledgement: the server is frozen (SIGSTOP) before the mail goes out, so the mail
cannot have been handled, and then SIGKILLed; the HLI restarts it.
"""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from maildrop import Maildir, compose, send, smtp_port
from modules.email_server.decode import decode_mail
from rhino_cli import launch
from tcx import keys
from tests.support import BusThread, rhino, wait_until

SCENARIO = """
name: mail-exactly-once
speed: 20
items:
  - {id: red-letter, kind: letter, color: red, at: meeting-table}
  - {id: green-book, kind: book, color: green, at: librarian-desk}
end: {max_time: 3600, when: time}
"""
RED = (
    "Could you please put the red letter on the meeting table in room A-111 on Michael's desk in room A-120."
)
GREEN = "Please bring the green book from the librarian's desk to Hanno's desk."


@pytest.fixture(scope="module")
def courier_system(tmp_path_factory):
    path = tmp_path_factory.mktemp("scn") / "mail.yaml"
    path.write_text(SCENARIO)
    up = rhino("up", "--speed", "20", "--scenario", str(path), "--timeout", "60", timeout=120)
    if up.returncode != 0:
        rhino("down")
        pytest.fail(f"rhino up failed:\n{up.stderr[-3000:]}")
    tb = BusThread("mail-once")
    yield tb.bus
    tb.close()
    rhino("down")


def mailbox(person: str) -> list[dict]:
    box = Maildir(Path(os.environ["RHINO_RUN_DIR"]) / "mail", person)
    mails = [decode_mail(box.read(i), i) for i in box.new_ids() + box.cur_ids()] if box.exists else []
    return [m | {"body": m["body"].strip()} for m in mails]


def replies_about(item: str, done: str) -> list[str]:
    """The robot's replies to wolfram about `item`, once the one starting with `done` is in his Maildir.

    The request turns "delivered" before the completion mail has gone through email_server and
    the stub, so the mail is waited for rather than read at once.
    """

    def bodies() -> list[str]:
        return [
            m["body"] for m in mailbox("wolfram") if m["sender"] == "rhino@a-wing.local" and item in m["body"]
        ]

    try:
        wait_until(lambda: any(b.startswith(done) for b in bodies()), 30, f"the mail '{done} ...'", step=0.5)
    except AssertionError as exc:
        raise AssertionError(
            f"{exc}; wolfram's mailbox: {[m['subject'] + ': ' + m['body'] for m in mailbox('wolfram')]}"
        ) from None
    return bodies()


def requests(bus) -> list[dict]:
    return bus.call(keys.srv("src_agent", "requests"), {}, timeout=5.0).data


def mail_job(bus, body: str, module: str, item: str) -> dict:
    """Freeze `module`, mail the job, kill the module while the mail is unacknowledged, wait for the delivery.

    Freezing, sending and killing take milliseconds (in process); the HLI notices a frozen module
    only after 3 s, and the SRC cannot acknowledge the mail without both servers.
    """
    robot = Maildir(Path(os.environ["RHINO_RUN_DIR"]) / "mail", "rhino")
    before = set(robot.new_ids() + robot.cur_ids())
    assert launch.kill(module, "STOP") == 0
    send(
        compose("wolfram@a-wing.local", "rhino", f"{item} please", body), "127.0.0.1", smtp_port()
    )  # the stub said 250
    (mail_id,) = set(robot.new_ids()) - before
    assert robot.is_new(mail_id)  # not acknowledged: the kill falls between the 250 and the acknowledgement
    assert launch.kill(module) == 0
    done = wait_until(
        lambda: [r for r in requests(bus) if r["item"] == item and r["status"] in ("delivered", "failed")],
        150,
        f"the {item} delivered after {module} came back",
        step=0.5,
    )
    assert not robot.is_new(mail_id)  # acknowledged in the end
    return done[0] | {"mail_id": mail_id}


@pytest.mark.slow  # ~30 s with its system; the default run keeps mail across a crashed email server
# in tests/mail (test_email_restart, test_email_dedupe: unacknowledged mail survives, once)
def test_a_mail_job_survives_a_killed_email_server_and_is_done_once(courier_system):
    r = mail_job(courier_system, RED, "email_server", "red-letter")
    assert (r["status"], r["source"], r["from"], r["text"], r["at"], r["to"]) == (
        "delivered",
        "mail",
        "wolfram@a-wing.local",
        RED,
        "meeting-table",
        "michael-desk",
    ), r["reason"]
    assert [q["item"] for q in requests(courier_system)].count("red-letter") == 1
    replies = replies_about("red letter", "I have delivered the red letter")
    assert (
        replies.count(
            "I will deliver the red letter on the meeting table "
            "in room A-111 to Michael's desk in room A-120."
        )
        == 1
    )
    assert len([b for b in replies if b.startswith("I have delivered the red letter")]) == 1


@pytest.mark.slow  # ~11 s; the killed email server above keeps exactly-once in the default run
def test_a_mail_job_survives_a_killed_language_server_and_is_done_once(courier_system):
    r = mail_job(courier_system, GREEN, "nl_server", "green-book")
    assert (r["status"], r["source"], r["at"], r["to"]) == (
        "delivered",
        "mail",
        "librarian-desk",
        "hanno-desk",
    ), r["reason"]
    assert [q["item"] for q in requests(courier_system)].count("green-book") == 1
    replies = replies_about("green book", "I have delivered the green book to Hanno's desk")
    assert replies.count("I will deliver the green book on the librarian's desk to Hanno's desk.") == 1
    assert len([b for b in replies if b.startswith("I have delivered the green book to Hanno's desk")]) == 1
