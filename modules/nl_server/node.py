"""The language server process (book §3.1.2, §6.4.1).

Services:
- `srv/interpret` {from, subject?, body, date?, message_id?, in_reply_to?, context?: [term]}
  → {speech_act, parse: {text, data, pretty, sentences}, resolution: {status, readings, reason}}
- `srv/generate` {term (Lisp text or data), speaker?, addressee?} → {text}
- `srv/examples` {} → {examples: [sentence]}
References are resolved against the map server's objects (`select o`, fetched once the map
server is alive and kept: the map is static). Questions the robot sends (seen on
`rhino/email_server/sent`) are remembered, so an answer to one resolves against its readings.
"""

from __future__ import annotations

from typing import Any

from modules.nl_server.examples import examples
from modules.nl_server.generator import GenerationError, say
from modules.nl_server.interpreter import Interpreter, Mail
from modules.nl_server.parser import grammar
from modules.nl_server.speech_acts import person_of_address
from modules.nl_server.terms import Term, TermError
from tcx import keys, topics
from tcx.bus import Deferred
from tcx.messages import MailSent, Reply
from tcx.module import Module
from tcx.params import MAILBOX, Param

MAP_QUERY = keys.srv("map_server", "query")


def term_arg(value: Any, what: str = "term") -> Term:
    """A term from a service argument: Lisp text or nested lists."""
    try:
        return Term.read(value) if isinstance(value, str) else Term.from_data(value)
    except TermError as exc:
        raise ValueError(f"{what}: {exc}") from None


class NlServer(Module):
    """Interprets mail as speech acts resolved against the map; generates pseudo-English."""

    NAME = "nl_server"
    PARAMS = {
        "robot": Param("rhino", pattern=MAILBOX, doc="the robot's name and mailbox"),
        "map_timeout": Param(3.0, min=0.1, max=120.0, doc="wall s for the map server to answer"),
    }

    def setup(self) -> None:
        grammar()  # compile now rather than on the first mail
        self.interpreter: Interpreter | None = None
        self.interpreted = 0
        self._waiting: list[tuple[Mail, list[Term] | None, Deferred]] = []
        self._unseen_sent: list[MailSent] = []
        self._asking = False
        self.bus.serve(keys.srv(self.NAME, "interpret"), self._interpret)
        self.bus.serve(keys.srv(self.NAME, "generate"), self._generate)
        self.bus.serve(keys.srv(self.NAME, "examples"), lambda _args: {"examples": examples()})
        self.bus.on(topics.MAIL_SENT, self._on_sent)
        self.bus.watch_alive(self._on_alive)

    # ------------------------------------------------------------------ the map
    def _on_alive(self, module: str, up: bool) -> None:
        if module == "map_server" and up and self.interpreter is None:
            self._load_map()

    def _load_map(self) -> None:
        if not self._asking:
            self._asking = True
            self.bus.call_async(
                MAP_QUERY, {"query": "select o"}, self._on_map, timeout=float(self.params["map_timeout"])
            )

    def _on_map(self, reply: Reply | None) -> None:
        self._asking = False
        if reply is None or not reply.ok or not isinstance(reply.data, list):
            error = (
                "the map server is unavailable"
                if reply is None
                else f"the map server failed: {reply.error or 'bad reply'}"
            )
            waiting, self._waiting = self._waiting, []
            for _mail, _context, deferred in waiting:
                deferred.reject(f"cannot resolve references: {error}")
            return
        self.interpreter = Interpreter(reply.data, self.params["robot"])
        for sent in self._unseen_sent:
            self.interpreter.remember_sent(sent.message_id, sent.to, sent.body)
        self._unseen_sent.clear()
        waiting, self._waiting = self._waiting, []
        for mail, context, deferred in waiting:
            deferred.resolve(self._run(mail, context))

    # ------------------------------------------------------------------ services
    def _interpret(self, args: dict[str, Any]) -> Any:
        mail = Mail.from_dict(args)
        raw = args.get("context")
        if raw is not None and not isinstance(raw, list):
            raise ValueError("context must be a list of terms (the readings of the question answered)")
        context = [term_arg(t, "context") for t in raw] if raw is not None else None
        if self.interpreter is not None:
            return self._run(mail, context)
        deferred = Deferred()
        self._waiting.append((mail, context, deferred))
        self._load_map()
        return deferred

    def _run(self, mail: Mail, context: list[Term] | None) -> dict[str, Any]:
        assert self.interpreter is not None
        self.interpreted += 1
        return self.interpreter.interpret(mail, context).to_dict(self.params["robot"])

    def _generate(self, args: dict[str, Any]) -> dict[str, Any]:
        term = term_arg(args["term"])
        speaker, addressee = args.get("speaker"), args.get("addressee")
        for name, value in (("speaker", speaker), ("addressee", addressee)):
            if value is not None and not isinstance(value, str):
                raise ValueError(f"{name} must be a person's name or address")
        who = [person_of_address(v) if v else None for v in (speaker, addressee)]
        try:
            return {"text": say(term, who[0], who[1], self.params["robot"])}
        except GenerationError as exc:
            raise ValueError(str(exc)) from None

    def _on_sent(self, msg: MailSent, _key: str) -> None:
        if self.interpreter is None:
            self._unseen_sent = (self._unseen_sent + [msg])[-64:]
        else:
            self.interpreter.remember_sent(msg.message_id, msg.to, msg.body)

    def info(self) -> dict[str, Any]:
        return {
            "interpreted": self.interpreted,
            "map_objects": len(self.interpreter.resolver.objects) if self.interpreter else 0,
        }
