"""`rhino mail send | inbox` against the real stub, and `rhino nl parse` without any bus."""

from __future__ import annotations

import json

from tests.mail.conftest import box
from tests.support import free_port, rhino


def test_mail_send_and_inbox(stub, mail_env):
    res = rhino(
        "mail",
        "send",
        "--from",
        "wolfram",
        "--subject",
        "Library book",
        "Bring the red letter to Jan's desk",
        env=mail_env,
    )
    assert res.returncode == 0, res.stderr
    message_id = res.stdout.strip()
    assert message_id.startswith("<") and any(
        message_id.encode() in box(mail_env, "rhino").read(i) for i in box(mail_env, "rhino").new_ids()
    )
    res = rhino(
        "mail",
        "send",
        "--from",
        "rhino",
        "--to",
        "jan",
        "--subject",
        "Your request",
        "--in-reply-to",
        message_id,
        "I will deliver the red letter to your desk.",
        env=mail_env,
    )
    assert res.returncode == 0, res.stderr
    inbox = json.loads(rhino("mail", "inbox", "jan@a-wing.local", "--json", env=mail_env).stdout)
    assert [(m["sender"], m["subject"], m["in_reply_to"], m["seen"]) for m in inbox] == [
        ("rhino@a-wing.local", "Your request", message_id, False)
    ]
    assert inbox[0]["body"].strip() == "I will deliver the red letter to your desk."
    text = rhino("mail", "inbox", "jan", env=mail_env)
    assert "Your request" in text.stdout and "I will deliver" in text.stdout
    assert json.loads(rhino("mail", "inbox", "oleg", "--json", env=mail_env).stdout) == []


def test_mail_send_errors_are_clear(stub, mail_env):
    refused = rhino("mail", "send", "--from", "peters2@cs.uni-bonn.de", "hello", env=mail_env)
    assert refused.returncode == 1 and "550" in refused.stderr
    down = rhino(
        "mail", "send", "--from", "wolfram", "hello", env={**mail_env, "RHINO_SMTP_PORT": str(free_port())}
    )
    assert down.returncode == 1 and "not reachable" in down.stderr and "rhino up" in down.stderr
    bad = rhino("mail", "inbox", "bob@gmail.com", env=mail_env)
    assert bad.returncode == 2 and "not an address in a-wing.local" in bad.stderr


def test_nl_parse_prints_the_speech_act_parse_and_resolution():
    res = rhino(
        "nl",
        "parse",
        "Could you bring the book on the desk in room A-120 to the library",
        "--from",
        "librarian",
        "--date",
        "Fri, 24 Oct 1997 12:03:57",
    )
    assert res.returncode == 0, res.stderr
    assert "(REQUEST :SENDER" in res.stdout and "(THE PERSON (NAME LIBRARIAN))" in res.stdout
    assert "ambiguous: the desk in room A-120 could be michael-desk or dieter-desk" in res.stdout
    assert "1. Deliver the book on Michael's desk in room A-120 to the library." in res.stdout
    data = json.loads(
        rhino(
            "nl",
            "parse",
            "I will be out of the library for 45 minutes",
            "--from",
            "librarian@a-wing.local",
            "--date",
            "Fri, 24 Oct 1997 12:00:00",
            "--json",
        ).stdout
    )
    assert data["speech_act"]["performative"] == "INFORM"
    assert data["resolution"]["readings"][0]["times"]["end"] == "1997-10-24T12:45:00"
    garbage = json.loads(rhino("nl", "parse", "lorem ipsum", "--json").stdout)
    assert garbage["resolution"]["status"] == "unparsable" and "lorem" in garbage["resolution"]["reason"]
