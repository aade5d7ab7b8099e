"""The SMTP stub process: aiosmtpd on 127.0.0.1, Maildirs under `<run dir>/mail/<person>`.

Parameter `port` (0: env `RHINO_SMTP_PORT`, else 2525; see `maildrop.config`). After storing a
message it publishes `rhino/mail_stub/delivered` {to, id}: a hint for the email server;
the Maildir is the truth.
"""

from __future__ import annotations

import logging
import socket
from typing import Any

from aiosmtpd.controller import Controller

from maildrop import HOST, mail_root, make_root, smtp_port
from modules.mail_stub.smtp import MAX_SIZE, StubHandler
from tcx import topics
from tcx.messages import MailDelivered
from tcx.module import Module
from tcx.params import MAIL_DOMAIN, PORT_MAX, Param


def _check_free(port: int) -> None:
    with socket.socket() as probe:
        probe.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # as asyncio's server does
        probe.bind((HOST, port))


class MailStub(Module):
    """The building's mail server: accepts mail for its domain only (the map's: a-wing.local on the
    A-wing), stores it durably."""

    NAME = "mail_stub"
    PARAMS = {
        "port": Param(0, min=0, max=PORT_MAX, doc="SMTP port; 0: RHINO_SMTP_PORT, else 2525"),
        "domain": MAIL_DOMAIN,
        "max_size": Param(MAX_SIZE, min=1024, max=64 * 2**20, doc="bytes: larger mail is refused (552)"),
    }

    def setup(self) -> None:
        logging.getLogger("mail.log").setLevel(logging.WARNING)  # aiosmtpd logs every SMTP command at INFO
        self.port = smtp_port(self.params["port"])
        self.root = make_root(mail_root())  # 0700, as are the Maildirs in it
        self.handler = StubHandler(self.root, self.params["domain"], self._stored)
        self.controller = Controller(
            self.handler,
            hostname=HOST,
            port=self.port,
            ready_timeout=3.0,
            data_size_limit=int(self.params["max_size"]),
            enable_SMTPUTF8=True,
            server_hostname=self.params["domain"],
        )
        try:
            _check_free(self.port)  # aiosmtpd only reports a failed bind after its ready timeout
            self.controller.start()
        except (OSError, TimeoutError) as exc:
            self.bus.close()  # an open zenoh session would keep the failing process alive
            raise SystemExit(f"mail_stub: cannot listen on {HOST}:{self.port}: {exc}") from None

    def _stored(self, person: str, msg_id: str) -> None:
        # aiosmtpd's thread: hand the notification to the module's loop.
        self.loop.post(lambda: self.bus.send(topics.MAIL_DELIVERED, MailDelivered(person, msg_id)))

    def teardown(self) -> None:
        self.controller.stop()

    def info(self) -> dict[str, Any]:
        return {"port": self.port, "delivered": self.handler.delivered, "refused": self.handler.refused}
