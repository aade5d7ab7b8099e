"""INTERPRET-SPEECH-ACT (book §3.1.2): a mail → speech act, parse, resolution.

    interp = Interpreter(SatdMap.load().objects())          # or the map server's objects
    result = interp.interpret(Mail("wolfram@a-wing.local", "Library book", body, date))
    result.speech_act.performative   # REQUEST
    result.parse.term                # (ACHIEVE (LOC (THE BOOK ...) (THE LOC ...)) (BEFORE ...))
    result.resolution.status         # ambiguous: result.resolution.readings has one per desk
    result.resolution.reply          # of an impossible job: "I cannot search for your red letter: ..."

To clarify, the robot sends `interp.generate(Term("OR", tuple(r.term for r in readings)),
speaker="rhino", addressee="wolfram")` and calls `remember_sent(message_id, to, body)` with
the mail it sent; the answer ("the first one", "Michael's desk") is then resolved against
that question's readings. Without the memory (after a restart) the question quoted in the
answer serves, or the caller passes the readings as `context`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Any

from modules.nl_server.examples import examples
from modules.nl_server.generator import Generator, say
from modules.nl_server.normalize import clean_body
from modules.nl_server.parser import Parser, ParseResult
from modules.nl_server.resolver import Resolution, Resolver
from modules.nl_server.speech_acts import SpeechAct, mail_date, performative, person_of_address
from modules.nl_server.terms import Term, party

MAX_REMEMBERED = 256


@dataclass
class Mail:
    sender: str  # address (or bare person name)
    subject: str = ""
    body: str = ""
    date: str = ""  # RFC 2822 or ISO 8601
    message_id: str = ""
    in_reply_to: str = ""

    @classmethod
    def from_dict(cls, args: dict[str, Any]) -> Mail:
        """From service arguments or an announced Email: 'from' or 'sender', the rest optional."""
        values = {"sender": args.get("from", args.get("sender"))}
        if not values["sender"]:
            raise ValueError("from (the sender's address) is required")
        for key in ("subject", "body", "date", "message_id", "in_reply_to"):
            values[key] = args.get(key) if args.get(key) is not None else ""
        for key, value in values.items():
            if not isinstance(value, str):
                raise ValueError(f"{'from' if key == 'sender' else key} must be a string")
        return cls(**values)


@dataclass
class Interpretation:
    speech_act: SpeechAct
    parse: ParseResult
    resolution: Resolution

    def to_dict(self, robot: str = "rhino") -> dict[str, Any]:
        term = self.parse.term
        return {
            "speech_act": self.speech_act.to_dict(robot),
            "parse": {
                "text": str(term) if term else None,
                "data": term.to_data() if term else None,
                "pretty": term.pretty() if term else None,
                "sentences": self.parse.sentences,
            },
            "resolution": self.resolution.to_dict(),
        }


class Interpreter:
    def __init__(self, objects: Iterable[dict[str, Any]], robot: str = "rhino") -> None:
        self.robot = robot
        self.resolver = Resolver(objects, robot)
        self.parser = Parser([*self.resolver.people, robot, "nobody"], keep=self.resolver.topic_words)
        self._questions: OrderedDict[str, list[Term]] = OrderedDict()

    def interpret(self, mail: Mail, context: list[Term] | None = None) -> Interpretation:
        sender = person_of_address(mail.sender)
        speaker, addressee = party(sender, self.robot), party(self.robot, self.robot)
        own, quoted = clean_body(mail.body, sender)
        parsed = self.parser.parse(own, speaker, addressee)
        if context is None:
            context = self._questions.get(mail.in_reply_to.strip()) or self._quoted_question(quoted, speaker)
        date = mail_date(mail.date)
        if parsed.term is None:
            resolution = Resolution("unparsable", [], parsed.reason)
        else:
            resolution = self.resolver.resolve(parsed.term, date, context)
            if resolution.status == "impossible":
                resolution.reply = Generator(addressee, speaker).refusal(parsed.term, resolution.reason)
        act = SpeechAct(
            performative(parsed.term, bool(context)),
            sender,
            self.robot,
            date.isoformat(timespec="seconds") if date else "",
            parsed.term,
            mail.subject,
            mail.sender,
            mail.message_id,
            mail.in_reply_to,
        )
        return Interpretation(act, parsed, resolution)

    def generate(self, term: Term, speaker: str | None = None, addressee: str | None = None) -> str:
        """EXECUTE-SPEECH-ACT's text: the term in pseudo-English from `speaker` to `addressee`."""
        return say(term, speaker, addressee, self.robot)

    def remember_sent(self, message_id: str, to: str, body: str) -> bool:
        """Note the readings of a question the robot sent; True if the mail was one."""
        question = self._quoted_question(clean_body(body)[0], party(person_of_address(to), self.robot))
        if not question or not message_id:
            return False
        self._questions[message_id.strip()] = question
        while len(self._questions) > MAX_REMEMBERED:
            self._questions.popitem(last=False)
        return True

    def _quoted_question(self, text: str, asked: Term) -> list[Term] | None:
        """The readings of 'Do you mean ... or ...?' in text the robot wrote to `asked`."""
        if "mean" not in text.lower():
            return None
        parsed = self.parser.parse(text, party(self.robot, self.robot), asked)
        if parsed.term is not None and parsed.term.head == "OR":
            return [t for t in parsed.term.args if isinstance(t, Term)]
        return None

    @staticmethod
    def examples() -> list[str]:
        return examples()
