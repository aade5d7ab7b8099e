"""The email server process (book §2.3.1, §3.1.2).

Keys:
- `rhino/email_server/mail` (Email): NEW-EMAIL? — one message per new mail. A mail is
  announced once a subscriber listens (a publication to nobody would be lost), again after
  this process restarts while it is unacknowledged, and on `srv/unacked`.
- `rhino/email_server/last` (Email, latched): LAST-EMAIL.
- `rhino/email_server/sent` (MailSent): every mail the robot sent.
Services: `srv/ack` {id} → {id, acked, already}; `srv/unacked` {} → {mails: [...]}
(re-announced too); `srv/send` {to, subject, body, in_reply_to?} → {message_id, to}.

New mail is noticed when the stub publishes `rhino/mail_stub/delivered`, at start-up, and by
a rescan every `rescan` wall seconds in case a notification was lost. A copy of a mail it had
before (same Message-ID, announced or acknowledged, also before a restart) is never announced:
it is acknowledged quietly (`inbox`, `dedupe`), so one mail is one job however often it came.
Mail from someone the robot takes no jobs from (`senders`: the envelope sender must be the
`From:` and a person of the map, parameter `map`) is never announced: it is moved to the
Maildir folder `.Refused` with its reason, logged at WARNING and counted (`refused` in the
status; `rhino mail refused` lists them).
"""

from __future__ import annotations

import threading
from typing import Any

from maildrop import Maildir, MaildirError, SendError, compose, mail_root, send, smtp_port
from maps.satd import SatdMap
from modules.email_server.inbox import Inbox
from modules.email_server.senders import Senders
from tcx import keys, topics
from tcx.bus import Deferred
from tcx.messages import Email, MailDelivered, MailSent
from tcx.module import Module
from tcx.params import MAIL_DOMAIN, MAP, PORT_MAX, ROBOT_MAILBOX, Param


class EmailServer(Module):
    """The robot's mailbox on the bus: announces mail, keeps it until acknowledged, sends mail."""

    NAME = "email_server"
    PARAMS = {  # read at start
        "robot": ROBOT_MAILBOX,
        "domain": MAIL_DOMAIN,
        "map": MAP,  # whose mail is a request: its people (or, with none, its mail domain)
        "smtp_port": Param(0, min=0, max=PORT_MAX, doc="the stub's SMTP port; 0: RHINO_SMTP_PORT, else 2525"),
        "rescan": Param(5.0, min=0.1, max=3600.0, doc="wall s between scans of the Maildir"),
    }

    def setup(self) -> None:
        self.address = f"{self.params['robot']}@{self.params['domain']}"
        self.port = smtp_port(self.params["smtp_port"])
        senders = Senders.of_map(SatdMap.load(self.params["map"]))
        self.inbox = Inbox(Maildir(mail_root(), self.params["robot"]), senders)
        self.announced = 0
        self.sent = 0
        self._pending: list[dict[str, Any]] = []
        self._last_id = ""
        self.bus.on(topics.MAIL_DELIVERED, self._on_delivered)
        self.bus.serve(keys.srv(self.NAME, "ack"), self._ack)
        self.bus.serve(keys.srv(self.NAME, "unacked"), self._unacked)
        self.bus.serve(keys.srv(self.NAME, "send"), self._send)
        self._listening = self.bus.watch_matching(topics.MAIL.key, self._on_matching)
        newest = self.inbox.newest()
        if newest is not None:
            self._latch(newest)
        self.loop.call_every(float(self.params["rescan"]), self._scan, first=0.0)

    # ------------------------------------------------------------------ incoming
    def _on_delivered(self, msg: MailDelivered, _key: str) -> None:
        if msg.to == self.params["robot"]:
            self._scan()

    def _scan(self) -> None:
        fresh = self.inbox.scan()
        if fresh:
            self._latch(fresh[-1])
            self._pending.extend(fresh)
            self._flush()

    def _on_matching(self, matching: bool) -> None:
        self._listening = matching
        self._flush()

    def _flush(self) -> None:
        if not self._listening:
            return
        pending, self._pending = self._pending, []
        for mail in pending:
            if self.inbox.maildir.is_new(mail["id"]):  # not acknowledged while waiting
                self._announce(mail)

    def _announce(self, mail: dict[str, Any]) -> None:
        self.bus.send(topics.MAIL, Email(**mail, t=self.clock.now()))
        self.announced += 1

    def _latch(self, mail: dict[str, Any]) -> None:
        if mail["id"] != self._last_id:
            self._last_id = mail["id"]
            self.bus.send(topics.LAST_MAIL, Email(**mail, t=self.clock.now()))

    # ------------------------------------------------------------------ services
    def _ack(self, args: dict[str, Any]) -> dict[str, Any]:
        msg_id = args["id"]
        if not isinstance(msg_id, str):
            raise ValueError("id must be the mail's id (a string)")
        try:
            moved = self.inbox.ack(msg_id)
        except KeyError:
            raise ValueError(f"no mail with id {msg_id!r}") from None
        except MaildirError as exc:
            raise ValueError(str(exc)) from None
        return {"id": msg_id, "acked": True, "already": not moved}

    def _unacked(self, _args: dict[str, Any]) -> dict[str, Any]:
        fresh = self.inbox.scan()  # copies of known mail that came meanwhile are set aside first
        if fresh:
            self._latch(fresh[-1])
            self._pending.extend(fresh)  # announced below; if nobody listens, again when one does
        mails = self.inbox.unacked()
        for mail in mails:
            self._announce(mail)
        if self._listening:
            self._pending.clear()  # just announced: not again when the waiting list is flushed
        return {"mails": [Email(**m, t=self.clock.now()).__dict__ for m in mails]}

    def _send(self, args: dict[str, Any]) -> Deferred:
        msg = compose(
            self.address,
            args["to"],
            args.get("subject", ""),
            args["body"],
            args.get("in_reply_to") or "",
            self.params["domain"],
        )
        reply = Deferred()

        def work() -> None:
            try:
                send(msg, port=self.port)
            except SendError as exc:
                error = str(exc)
                self.loop.post(lambda: reply.reject(error))
                return
            self.loop.post(lambda: self._sent(msg, reply))

        threading.Thread(target=work, name="smtp-send", daemon=True).start()  # SMTP must not block the loop
        return reply

    def _sent(self, msg: Any, reply: Deferred) -> None:
        self.sent += 1
        body = msg.get_content()
        self.bus.send(
            topics.MAIL_SENT,
            MailSent(
                self.clock.now(), msg["To"], msg["Subject"], body, msg["Message-ID"], msg["In-Reply-To"] or ""
            ),
        )
        reply.resolve({"message_id": msg["Message-ID"], "to": msg["To"]})

    def info(self) -> dict[str, Any]:
        return {
            "announced": self.announced,
            "sent": self.sent,
            "waiting_for_listener": len(self._pending),
            "duplicates": self.inbox.duplicates,
            "unreadable": self.inbox.unreadable,
            "refused": self.inbox.refused,
        }
