"""The `maildrop` library: plain Python that the stub, the email server and the CLI share."""

from __future__ import annotations

import subprocess
import sys
from email import message_from_bytes
from pathlib import Path

import pytest

import maildrop
from maildrop import DOMAIN, HOST, address_of, compose, mail_root, smtp_port

ROOT = Path(__file__).resolve().parents[2]


def test_maildrop_imports_no_bus_and_no_process_code():
    probe = (
        "import sys, maildrop, maildrop.config, maildrop.maildir, maildrop.outgoing\n"
        "bad = sorted(m for m in sys.modules if m.split('.')[0] in "
        "('zenoh', 'tcx', 'modules', 'src_agent', 'rhino_cli', 'aiosmtpd', 'msgpack'))\n"
        "print(','.join(bad))\n"
    )
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_the_moved_modules_are_gone():
    assert not (ROOT / "modules" / "mail_stub" / "maildir.py").exists()
    assert not (ROOT / "modules" / "mail_stub" / "config.py").exists()
    assert not (ROOT / "modules" / "email_server" / "outbox.py").exists()
    assert maildrop.__doc__ and "one implementation" in maildrop.__doc__


def test_conventions(monkeypatch, tmp_path):
    monkeypatch.delenv("RHINO_SMTP_PORT", raising=False)
    assert (DOMAIN, HOST, smtp_port()) == ("a-wing.local", "127.0.0.1", 2525)
    monkeypatch.setenv("RHINO_SMTP_PORT", "2600")
    assert smtp_port() == 2600 and smtp_port(2700) == 2700
    monkeypatch.setenv("RHINO_RUN_DIR", str(tmp_path))
    assert mail_root() == tmp_path.resolve() / "mail"
    monkeypatch.delenv("RHINO_RUN_DIR")
    monkeypatch.delenv("RHINO_RUN", raising=False)
    assert mail_root() == ROOT / "run" / "mail"


def test_compose_fills_in_person_names_and_keeps_headers_on_one_line():
    msg = compose("rhino", "michael", "Your\r\nrequest\n Bcc: x@y", "I will.", "<q1@a-wing.local>\r\nX: y")
    assert (msg["From"], msg["To"]) == ("rhino@a-wing.local", "michael@a-wing.local")
    assert msg["Subject"] == "Your request Bcc: x@y" and msg["In-Reply-To"] == "<q1@a-wing.local> X: y"
    assert msg["Message-ID"].endswith("@a-wing.local>")
    assert compose("rhino", "jan", "", "x")["Message-ID"] != msg["Message-ID"]
    parsed = message_from_bytes(msg.as_bytes())
    assert parsed.get_all("Bcc") is None and parsed.get_all("X") is None
    assert address_of(" jan ") == "jan@a-wing.local" and address_of("a@b.c") == "a@b.c"


@pytest.mark.parametrize(
    "args",
    [
        ("rhino", "a, b", "s", "x"),
        ("rhino", "", "s", "x"),
        ("rhino", "a\nb", "s", "x"),
        ("", "jan", "s", "x"),
        ("rhino", "jan", "s", 3),
        ("rhino", "jan", "s", "x" * 1_100_000),
        ("rhino\r\nBcc: x@y", "jan", "s", "x"),
    ],
)
def test_compose_refuses_what_cannot_be_one_mail(args):
    with pytest.raises(ValueError):
        compose(*args)
