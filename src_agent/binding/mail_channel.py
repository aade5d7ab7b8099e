"""The mail channel of the SRC on the bus: INTERPRET-SPEECH-ACT and EXECUTE-SPEECH-ACT :EMAIL.

    interpret → rhino/nl_server/srv/interpret    (the mail, its time as the robot's clock says, the readings
                                                  asked about)
    say       → rhino/nl_server/srv/generate     (a term in pseudo-English) → rhino/email_server/srv/send
    ack       → rhino/email_server/srv/ack       (the mail's outcome is journaled: the server may forget it)

The robot's mail leaves in the order it was said; while the language or the email server is
down (killed, restarting) it waits and is tried again, so no reply is lost. Every mail sent is
a `mail-sent` event of the trace. Bus callbacks run on the module loop; results go to the
interpreter thread through `post`.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from tcx import keys
from tcx.bus import Bus
from tcx.messages import Reply

RETRY = 2.0  # wall s before the channel tries a server again (infrastructure, not plan time)
INTERPRET = keys.srv("nl_server", "interpret")
GENERATE = keys.srv("nl_server", "generate")
EXAMPLES = keys.srv("nl_server", "examples")
SEND = keys.srv("email_server", "send")
ACK = keys.srv("email_server", "ack")


@dataclass
class Outgoing:
    to: str
    subject: str
    in_reply_to: str
    term: str | None
    text: str
    examples: bool
    done: Callable[[str], None] | None
    body: str | None = None
    lines: list[str] = field(default_factory=list)


class BusMailChannel:
    def __init__(
        self, bus: Bus, loop: Any, post: Callable[..., None], trace: Callable[..., None], robot: str = "rhino"
    ) -> None:
        self.bus, self.loop, self.post, self.trace, self.robot = bus, loop, post, trace, robot
        self._out: deque[Outgoing] = deque()
        self._busy = False
        self._examples: list[str] | None = None

    # ------------------------------------------------------------------ in
    def interpret(
        self,
        mail: dict[str, Any],
        date: str,
        context: list[str] | None,
        done: Callable[[dict[str, Any] | None, str | None], None],
    ) -> None:
        args = {
            "from": mail.get("sender") or "",
            "subject": mail.get("subject") or "",
            "body": mail.get("body") or "",
            "date": date,
            "message_id": mail.get("message_id") or "",
            "in_reply_to": mail.get("in_reply_to") or "",
        }
        if context is not None:
            args["context"] = context

        def reply(r: Reply | None) -> None:
            if r is None:
                self.post(done, None, None)
            elif r.ok:
                self.post(done, r.data, None)
            elif "unavailable" in (r.error or "") or "cannot resolve references" in (r.error or ""):
                self.post(done, None, None)  # the map server is not there yet: try again later
            else:
                self.post(done, None, r.error or "refused")

        self.loop.post(lambda: self.bus.call_async(INTERPRET, args, reply, timeout=10.0))

    def ack(self, mail_id: str) -> None:
        def reply(r: Reply | None) -> None:
            if r is None:
                self.loop.call_later(RETRY, lambda: self.ack(mail_id))  # re-announced anyway after a restart

        self.loop.post(lambda: self.bus.call_async(ACK, {"id": mail_id}, reply, timeout=5.0))

    # ------------------------------------------------------------------ out
    def say(
        self,
        to: str,
        subject: str,
        in_reply_to: str = "",
        *,
        term: str | None = None,
        text: str = "",
        examples: bool = False,
        done: Callable[[str], None] | None = None,
    ) -> None:
        mail = Outgoing(to, subject, in_reply_to, term, text, examples, done)
        self.loop.post(lambda: self._queue(mail))

    def _queue(self, mail: Outgoing) -> None:
        self._out.append(mail)
        self._pump()

    def _pump(self) -> None:
        if self._busy or not self._out:
            return
        mail = self._out[0]
        self._busy = True
        if mail.term is not None and not mail.lines:
            self.bus.call_async(
                GENERATE,
                {"term": mail.term, "speaker": self.robot, "addressee": mail.to},
                lambda r: self._generated(mail, r),
                timeout=5.0,
            )
        elif mail.examples and self._examples is None:
            self.bus.call_async(EXAMPLES, {}, self._got_examples, timeout=5.0)
        else:
            mail.body = mail.body or self._body(mail)
            self.bus.call_async(
                SEND,
                {"to": mail.to, "subject": mail.subject, "body": mail.body, "in_reply_to": mail.in_reply_to},
                lambda r: self._sent(mail, r),
                timeout=10.0,
            )

    def _generated(self, mail: Outgoing, r: Reply | None) -> None:
        if r is not None and r.ok:
            mail.lines = [r.data["text"]]
        elif r is not None:  # a term the generator has no words for: say it as the robot thinks it
            mail.lines = [str(mail.term)]
        self._again(r is None)

    def _got_examples(self, r: Reply | None) -> None:
        if r is not None:
            self._examples = list((r.data or {}).get("examples") or []) if r.ok else []
        self._again(r is None)

    def _body(self, mail: Outgoing) -> str:
        parts = [p for p in (mail.text, *mail.lines) if p]
        body = " ".join(parts) if not mail.text.endswith(":") else "\n".join(parts)
        if mail.examples and self._examples:
            body += "\n\nI understand sentences like these:\n" + "\n".join(f"  {s}" for s in self._examples)
        return body

    def _sent(self, mail: Outgoing, r: Reply | None) -> None:
        if r is not None and r.ok:
            self._out.popleft()
            message_id = str(r.data.get("message_id", ""))
            self.post(
                lambda: self.trace(
                    "mail-sent",
                    to=mail.to,
                    subject=mail.subject,
                    body=mail.body,
                    message_id=message_id,
                    in_reply_to=mail.in_reply_to,
                )
            )
            if mail.done is not None:
                self.post(mail.done, message_id)
        elif r is not None and "refused the recipient" in (r.error or ""):
            self._out.popleft()  # an address the stub will never take: the mail cannot go anywhere
            self.post(lambda: self.trace("failure", reason=f"mail to {mail.to} refused: {r.error}"))
        self._again(r is None or not r.ok)

    def _again(self, wait: bool) -> None:
        self._busy = False
        if wait:
            self.loop.call_later(RETRY, self._pump)
        else:
            self._pump()

    def pending(self) -> int:
        return len(self._out)
