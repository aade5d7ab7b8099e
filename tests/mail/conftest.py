"""Real mail processes for the tests: the SMTP stub (aiosmtpd) and a run directory of their own."""

from __future__ import annotations

import re
import smtplib
import socket
import subprocess
from pathlib import Path

import pytest

from maildrop import Maildir
from maps.satd import SatdMap
from modules.email_server.senders import Senders
from tests.support import BusThread, free_port, spawn, terminate, wait_until

AWING = Senders.of_map(SatdMap.load("a-wing"))  # whom the A-wing's robot takes jobs from


def stored(raw: bytes, sender: str = "wolfram@a-wing.local", to: str = "rhino@a-wing.local") -> bytes:
    """`raw` as the stub stores it, its envelope sender on top: for mail put into a Maildir directly."""
    return f"Return-Path: <{sender}>\nDelivered-To: {to}\n".encode() + raw


@pytest.fixture(scope="module")
def mail_env(tmp_path_factory: pytest.TempPathFactory) -> dict[str, str]:
    return {
        "RHINO_RUN_DIR": str(tmp_path_factory.mktemp("mailrun")),
        "RHINO_SMTP_PORT": str(free_port()),
        "RHINO_CLOCK": "wall",
    }


def wait_listening(port: int, proc: subprocess.Popen, timeout: float = 20.0) -> None:
    def up() -> bool:
        if proc.poll() is not None:
            raise AssertionError(f"the mail stub exited: {proc.stderr.read() if proc.stderr else ''}")
        try:
            with socket.create_connection(("127.0.0.1", port), 0.2):
                return True
        except OSError:
            return False

    wait_until(up, timeout, f"the SMTP stub to listen on {port}")


@pytest.fixture(scope="module")
def stub(router, mail_env):
    proc = spawn("-m", "modules.mail_stub", env=mail_env)
    wait_listening(int(mail_env["RHINO_SMTP_PORT"]), proc)
    yield proc
    terminate(proc)


@pytest.fixture(scope="module")
def bus():
    tb = BusThread("mail-test")
    yield tb.bus
    tb.close()


def box(env: dict[str, str], person: str) -> Maildir:
    return Maildir(Path(env["RHINO_RUN_DIR"]) / "mail", person)


def send(
    env: dict[str, str],
    raw: bytes | str,
    sender: str = "wolfram@a-wing.local",
    to: tuple[str, ...] = ("rhino@a-wing.local",),
) -> None:
    """SMTP through the stub; bytes get CRLF line ends, as a mail client sends them (smtplib does so
    for str only)."""
    if isinstance(raw, bytes):
        raw = re.sub(rb"\r?\n", b"\r\n", raw)
    with smtplib.SMTP("127.0.0.1", int(env["RHINO_SMTP_PORT"]), timeout=10) as smtp:
        smtp.sendmail(sender, list(to), raw)


def wait_alive(bus, names, timeout: float = 20.0) -> None:
    wait_until(lambda: set(names) <= set(bus.alive_modules(0.3)), timeout, f"{names} alive")
