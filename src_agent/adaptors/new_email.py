"""The NEW-EMAIL plan adaptor: jobs and news by mail, and the conversations they need (§3.1.2, §6.4.1).

    (with-plan-adaptor NEW-EMAIL NEW-EMAIL? :tactical (NEW-EMAIL)
      (with-policy (named CONVERSATIONS
                          (in-parallel (named QUERY-q1 (seq (wait-time 600) (REMIND q1)))))
        <the office courier>))

Every mail announced by the email server is interpreted by the language server (INTERPRET-
SPEECH-ACT) and answered by mail (EXECUTE-SPEECH-ACT on the :EMAIL channel):

- a request with one reading becomes a courier request (the path of `srv/request` and P-1) and
  is acknowledged ("I will deliver ..."); with several readings the sender gets a QUERY
  listing every reading, and a thread under CONVERSATIONS reminds them when no answer comes
  (sim time) and finally drops the job; the answer selects the reading; an impossible or
  unparsable request is rejected with the reason (and example sentences);
- cancellations and revisions go to the courier's cancel and revise paths;
- an inform about an absence becomes a belief about the person; a job that needs that person
  before its deadline is then impossible, and its sender gets the book's failure mail;
- completion and failure of every mail request are mailed to its sender;
- in the museum (the tour guide's controller, `src_agent.guide`) a TOUR request ("give us a
  tour about steam engines, 10 minutes") becomes a tour request (`request_tour`); one about a
  topic the museum has no exhibits for is answered with the topics it has.

Nothing is lost or done twice: a mail is acknowledged to the email server only once what it
caused is in the journal, and a re-announced mail whose outcome is journaled is only
acknowledged again. The robot's own mail goes through a journaled outbox: every mail is
journaled when said (`mail-out`) and when the email server took it (`mail-sent`), so a
controller restarted while a mail waited (the language or the email server down) sends it
then; a reply to a mail whose outcome did not reach the journal is dropped instead, since
that mail is re-announced and answered anew. A question's state (its reminders, when it was
last asked) travels in the `mail-out` record of the QUERY that asks it, so a controller that
dies while asking can neither lose the question's mail nor remember one it never sent. The
bus is behind a `MailChannel`; this class runs on the interpreter thread.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from typing import TYPE_CHECKING, Any, Protocol

from src_agent.dialogue.jobs import (
    Calendar,
    JobError,
    find_args,
    item_text,
    matches,
    place_of,
    place_text,
    request_args,
)
from src_agent.requests import Request
from src_agent.rpl import (
    Match,
    Node,
    RevisionRule,
    find_named,
    get_at,
    named,
    par,
    prim,
    ref,
    revise_running,
    seq,
    wait_time,
    with_plan_adaptor,
    with_policy,
)

if TYPE_CHECKING:
    from src_agent.knowledge import MapKnowledge
    from src_agent.rpl import Interpreter, Task

REMIND_AFTER = 600.0  # sim s without an answer before the robot reminds the sender of its question
REMINDERS = 2  # reminders before the robot drops the job
RETRY_AFTER = 5.0  # sim s before a mail the language server could not take is interpreted again

Done = Callable[[dict[str, Any] | None, str | None], None]


class Controller(Protocol):
    """What the adaptor needs of the controller it serves: the office courier (`Courier`), or the
    museum's tour guide (`Guide`: no delivery requests; it refuses them)."""

    ip: Interpreter
    km: MapKnowledge
    trace: Callable[..., None]
    top: Task | None
    adaptors: list[Callable[[Node], Node]]

    @property
    def requests(self) -> dict[str, Request]: ...

    @property
    def on_saved(self) -> list[Callable[[Request], None]]: ...

    def add_request(self, args: dict[str, Any]) -> Request: ...

    def record_rejected(self, args: dict[str, Any], reason: str) -> Request: ...

    def cancel_request(self, rid: str) -> Request: ...

    def revise_request(self, rid: str, changes: dict[str, Any]) -> Request: ...

    def fail_request(self, rid: str, reason: str, **data: Any) -> Request: ...


class TourDesk(Protocol):
    """Where tour requests go (the tour guide, `src_agent.guide.Guide`)."""

    def request_tour(
        self,
        topic: str | None = None,
        budget_s: float | None = None,
        source: str = "button",
        requester: str | None = None,
        exhibits: Sequence[str] | None = None,
    ) -> str: ...

    def topics(self) -> list[str]: ...


class MailChannel(Protocol):
    """The bus side: callbacks come back on the interpreter thread."""

    def interpret(self, mail: dict[str, Any], date: str, context: list[str] | None, done: Done) -> None: ...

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
    ) -> None: ...

    def ack(self, mail_id: str) -> None: ...


@dataclass
class Question:
    """A QUERY the robot sent to make a request unambiguous, and what it waits for."""

    id: str
    mail: str  # the request mail
    address: str
    subject: str
    message_id: str  # of the request mail: the QUERY answers it
    text: str
    readings: list[dict[str, Any]]
    asked_at: float
    reminders: int = 0
    asked: list[str] = field(default_factory=list)  # Message-IDs of the QUERY and its reminders
    open: bool = True

    @property
    def query(self) -> str:
        return "(OR " + " ".join(str(r["term"]) for r in self.readings) + ")"


class NewEmailAdaptor:
    def __init__(
        self,
        courier: Controller,
        channel: MailChannel,
        calendar: Calendar,
        journal: Callable[[dict[str, Any]], None],
        tours: TourDesk | None = None,
    ) -> None:
        """`courier`: the controller the mail is for; `tours`: where tour requests go (the
        museum's tour guide; None: the robot gives no tours)."""
        self.courier, self.ip, self.km = courier, courier.ip, courier.km
        self.tours = tours
        self.channel, self.calendar, self.journal = channel, calendar, journal
        self.trace = courier.trace
        self.inbox: dict[str, dict[str, Any]] = {}  # announced, not yet handled
        self.in_flight: set[str] = set()
        self.handled: dict[str, str] = {}  # mail id → outcome (journaled)
        self.questions: dict[str, Question] = {}
        self.absent: dict[str, float] = {}  # person → sim time they are back
        self.notified: set[str] = set()  # requests whose end was mailed
        self.outbox: dict[int, dict[str, Any]] = {}  # mail-out records the email server has not taken yet
        self._mails_said = 0
        self._answering: str | None = None  # the mail whose answer is being written
        self._failure_reasons: dict[str, list[str]] = {}
        self.dropped_records = 0  # journal records of the dialogue `restore` could not take back
        self._conversations: tuple[Any, ...] = ()
        self.ip.fluent("NEW-EMAIL?", False)
        self.ip.fluent("LAST-EMAIL", None)
        self.ip.register_primitive("NEW-EMAIL", self._new_email)
        self.ip.register_primitive("REMIND", self._remind)
        courier.on_saved.append(self._request_saved)
        courier.adaptors.append(self.adapted)

    # ------------------------------------------------------------------ the plan
    @staticmethod
    def adapted(plan_: Node) -> Node:
        """`plan_` under the NEW-EMAIL adaptor, with the conversations' threads beside it."""
        return with_plan_adaptor(
            "NEW-EMAIL",
            ref("NEW-EMAIL?"),
            with_policy(named("CONVERSATIONS", par()), plan_),
            tactical=["NEW-EMAIL"],
        )

    def _thread(self, q: Question) -> Node:
        left = max(0.0, round(q.asked_at + REMIND_AFTER - self.ip.now, 1))
        return named(f"QUERY-{q.id}", seq(wait_time(left), prim("REMIND", q.id)))

    def _open_questions_rule(self) -> RevisionRule:
        """OPEN-QUESTIONS: CONVERSATIONS holds one waiting thread per open question."""

        def applicable(plan: Node) -> Match | None:
            path = find_named(plan, "CONVERSATIONS")
            return Match(path, get_at(plan, path), {}) if path is not None else None

        def transform(plan: Node, match: Match) -> Node:
            return match.node.with_child(
                0, par(*[self._thread(q) for q in self.questions.values() if q.open])
            )

        return RevisionRule("OPEN-QUESTIONS", applicable, transform)

    def _revise_conversations(self) -> None:
        if self.courier.top is None:
            return
        state = (id(self.courier.top), *((q.id, q.asked_at) for q in self.questions.values() if q.open))
        if state == self._conversations:  # installed in this top-level plan (a restarted one has none yet)
            return
        self._conversations = state
        revise_running(self.ip, self.courier.top, self._open_questions_rule())
        self.trace(
            "plan-adaptation", adaptor="NEW-EMAIL", rule="OPEN-QUESTIONS", questions=[q for q, _ in state[1:]]
        )

    # ------------------------------------------------------------------ mail in (interpreter thread)
    def receive(self, mail: dict[str, Any]) -> None:
        """NEW-EMAIL? / LAST-EMAIL: the email server announced a mail (maybe again)."""
        mid = str(mail.get("id") or "")
        if not mid:
            return
        if mid in self.handled:
            self.channel.ack(mid)  # re-announced after a restart: its outcome is journaled already
            return
        if mid in self.inbox:
            return
        self.inbox[mid] = mail
        self.ip.fluents["LAST-EMAIL"].set({k: mail.get(k) for k in ("id", "sender", "subject", "body")})
        self.trace("mail-received", mail=mid, sender=mail.get("sender"), subject=mail.get("subject"))
        self.ip.fluents["NEW-EMAIL?"].set(True)

    def retry(self) -> None:
        """The language server is back: interpret what waits."""
        if set(self.inbox) - self.in_flight:
            self.ip.fluents["NEW-EMAIL?"].set(True)

    def _new_email(self, ctx: Any) -> None:
        """The adaptor: interpret the oldest waiting mail; install the open conversations.

        One mail at a time, in the order they came: requests keep the order of their mails, and
        an answer is read only after the question it answers was asked."""
        self.ip.fluents["NEW-EMAIL?"].set(False)
        for mid, mail in list(self.inbox.items())[:1]:
            if mid in self.in_flight:
                continue
            self.in_flight.add(mid)
            q = self._question_answered_by(mail)
            context = [str(r["term"]) for r in q.readings] if q else None
            self.channel.interpret(
                mail,
                self.calendar.iso(self.ip.now),
                context,
                lambda result, error, m=mid: self._interpreted(m, result, error),
            )
        self._revise_conversations()

    def _question_answered_by(self, mail: dict[str, Any]) -> Question | None:
        sender = str(mail.get("sender", "")).lower()
        open_ = [q for q in self.questions.values() if q.open and q.address.lower() == sender]
        replying = str(mail.get("in_reply_to") or "").strip()
        return next((q for q in open_ if replying in q.asked), open_[-1] if open_ else None)

    def _interpreted(self, mid: str, result: dict[str, Any] | None, error: str | None) -> None:
        self.in_flight.discard(mid)
        mail = self.inbox.get(mid)
        if mail is None or mid in self.handled:
            return
        if result is None and error is None:  # the language server is down: the mail waits, unacknowledged
            self.ip.call_later(RETRY_AFTER, self.retry)
            return
        self._answering = mid
        try:
            if result is None:
                outcome = self._unparsable(mail, error or "the language server refused it")
            else:
                act, res = result["speech_act"], result["resolution"]
                self.trace(
                    "speech-act",
                    mail=mid,
                    performative=act["performative"],
                    status=res["status"],
                    term=result["parse"]["text"],
                    reason=res["reason"] or None,
                )
                outcome = self._answer(mail, act, result["parse"], res)
        finally:
            self._answering = None
        self.handled[mid] = outcome
        self.journal({"type": "mail", "id": mid, "outcome": outcome})
        self.inbox.pop(mid, None)
        self.channel.ack(mid)
        self.ip.fluents["NEW-EMAIL?"].set(True)  # conversations may have changed

    # ------------------------------------------------------------------ what a mail means
    def _answer(
        self, mail: dict[str, Any], act: dict[str, Any], parse: dict[str, Any], res: dict[str, Any]
    ) -> str:
        data = parse.get("data")
        head = data[0] if isinstance(data, list) and data else None
        q = self._question_answered_by(mail)
        if res["status"] == "unparsable":
            return self._unparsable(mail, res["reason"])
        if q is not None and (
            act["performative"] == "REPLY" or str(mail.get("in_reply_to") or "").strip() in q.asked
        ):
            return self._reply_to_question(mail, q, res)
        if head == "AND":
            return self._reject(mail, "please send me one job per mail")
        if head == "TOUR":
            return self._tour(mail, res)
        if head == "ACHIEVE":
            if res["status"] == "resolved":
                return self._accept(mail, res["readings"][0], mail)
            if res["status"] == "ambiguous":
                return self._ask(mail, res["readings"])
            return self._reject(mail, res["reason"])
        if head == "FIND":
            if res["status"] == "resolved" and (res["readings"][0].get("job") or {}).get("kind") == "find":
                return self._search(mail, res["readings"][0])
            reason = res["reason"] or "I cannot search for that"
            return self._reject(mail, reason, said=res.get("reply") or None)
        if head in ("CANCEL", "REVISE"):
            return self._change(mail, data, res)
        if head == "HOLDS" and res["status"] == "resolved":
            return self._inform(mail, res["readings"][0])
        if act["performative"] == "QUERY":
            return self._status(mail)
        if res["status"] == "impossible":
            return self._reject(mail, res["reason"])
        self._say(mail, text="OK.")
        return "noted"

    def _accept(self, mail: dict[str, Any], reading: dict[str, Any], original: dict[str, Any]) -> str:
        return self._add_from_mail(
            mail["sender"],
            original,
            reading,
            lambda: request_args(reading, self.km, self.calendar),
            after=self._check_absences,
        )

    def _search(self, mail: dict[str, Any], reading: dict[str, Any]) -> str:
        """A search request (§6.4.3): the courier orders the places from the hints and looks."""
        return self._add_from_mail(
            mail["sender"],
            mail,
            reading,
            lambda: find_args(reading["job"], str(mail["sender"]), self.km, self.calendar),
            term=reading.get("term"),
        )

    def _add_from_mail(
        self,
        sender: str,
        original: dict[str, Any],
        reading: dict[str, Any],
        args_of: Callable[[], dict[str, Any]],
        after: Callable[[], Any] | None = None,
        **extra: Any,
    ) -> str:
        """Hand the courier the request a mail's reading asks for (its arguments from `args_of`,
        which may refuse with JobError) and answer the mail: refused, rejected, or committed."""
        try:
            r = self.courier.add_request(
                {
                    **args_of(),
                    "from": sender,
                    "address": sender,
                    "source": "mail",
                    "text": original.get("body", "").strip(),
                    "mail": original["id"],
                    **extra,
                }
            )
        except (JobError, ValueError) as exc:  # (the tour guide takes no deliveries)
            return self._reject(original, str(exc))
        if r.status == "rejected":
            self._say(original, text=f"I can't do that: {r.reason}.")
            return f"rejected {r.id}"
        self._say(original, term=f"(COMMIT {reading['term']})")
        if after is not None:
            after()
        return f"request {r.id}"

    def _tour(self, mail: dict[str, Any], res: dict[str, Any]) -> str:
        """A tour request (the museum, §6.2): to the tour guide, with its topic and length."""
        if res["status"] != "resolved":
            return self._reject(mail, res["reason"] or "I did not understand which tour you mean")
        if self.tours is None:
            return self._reject(mail, "I give no tours: I am the office courier")
        job = res["readings"][0].get("job") or {}
        topic, budget = job.get("topic"), job.get("budget_s")
        try:
            tid = self.tours.request_tour(
                topic=topic, budget_s=budget, source="mail", requester=str(mail["sender"])
            )
        except ValueError as exc:  # an UnknownTopic names the topics the museum has
            return self._reject(mail, str(exc))
        about = f" about {str(topic).replace('-', ' ')}" if topic else ""
        length = f" of about {round(budget / 60)} minutes" if budget else ""
        self._say(
            mail,
            text=f"I will give you a tour{about}{length} ({tid}). It starts at the central area "
            "as soon as I am free: please meet me there.",
        )
        return f"tour {tid}"

    def _reject(
        self, mail: dict[str, Any], reason: str, examples: bool = False, said: str | None = None
    ) -> str:
        """On record as rejected with `reason`; the sender is told it (or `said`, the language
        server's own sentence for it)."""
        r = self.courier.record_rejected(
            {
                "from": mail.get("sender"),
                "address": mail.get("sender"),
                "source": "mail",
                "text": str(mail.get("body", "")).strip()[:2000],
                "mail": mail["id"],
            },
            reason,
        )
        self.notified.add(r.id)
        self._say(mail, text=said or f"I can't do what you asked: {reason}.", examples=examples)
        return f"rejected {r.id}"

    def _unparsable(self, mail: dict[str, Any], reason: str) -> str:
        return self._reject(mail, f"I did not understand your mail ({reason})", examples=True)

    def _ask(self, mail: dict[str, Any], readings: list[dict[str, Any]]) -> str:
        qid = f"q{len(self.questions) + 1}"
        q = Question(
            qid,
            mail["id"],
            mail["sender"],
            str(mail.get("subject", "")),
            str(mail.get("message_id", "")),
            str(mail.get("body", "")).strip(),
            readings,
            self.ip.now,
        )
        self.questions[qid] = q
        self.trace(
            "query", question=qid, mail=mail["id"], to=q.address, readings=[r["text"] for r in readings]
        )
        self._send_query(q)
        return f"question {qid}"

    def _send_query(self, q: Question, prefix: str = "") -> None:
        """The QUERY of `q` (first asked, asked again, or a reminder), journaled with q's state."""
        self._send(q.address, f"Re: {q.subject}".strip(), q.message_id, term=q.query, text=prefix, question=q)

    def _reply_to_question(self, mail: dict[str, Any], q: Question, res: dict[str, Any]) -> str:
        original = {
            "id": q.mail,
            "sender": q.address,
            "subject": q.subject,
            "message_id": q.message_id,
            "body": q.text,
        }
        if res["status"] == "resolved":
            q.open = False
            self._save_question(q)
            self.trace("query-answered", question=q.id, reading=res["readings"][0]["text"])
            outcome = self._accept(
                mail, res["readings"][0], original | {"message_id": str(mail.get("message_id", ""))}
            )
            return f"answer {q.id}: {outcome}"
        if res["status"] == "ambiguous" and res["readings"]:
            q.readings, q.asked_at = res["readings"], self.ip.now
            self._send_query(q, prefix=f"Sorry, {res['reason']}.")
            return f"answer {q.id}: asked again"
        self._say(
            mail,
            text=(
                "Sorry, I did not understand which one you mean "
                f"({res['reason']}). Please answer my question."
            ),
        )
        return f"answer {q.id}: not understood"

    def _remind(self, ctx: Any, qid: str) -> None:
        """REMIND: no answer came in time. Ask again, or after REMINDERS reminders drop the job."""
        q = self.questions[qid]
        if not q.open:
            return
        if q.reminders < REMINDERS:
            q.reminders += 1
            q.asked_at = self.ip.now
            self.trace("query-reminder", question=qid, to=q.address, reminder=q.reminders)
            self._send_query(q, prefix="I am still waiting for your answer to my question.")
        else:
            q.open = False
            self._save_question(q)
            original = {
                "id": q.mail,
                "sender": q.address,
                "subject": q.subject,
                "message_id": q.message_id,
                "body": q.text,
            }
            self._reject(original, "you did not tell me which of the jobs you meant, so I dropped it")
        self.ip.fluents["NEW-EMAIL?"].set(True)

    def _change(self, mail: dict[str, Any], data: list[Any], res: dict[str, Any]) -> str:
        """Cancellations and revisions: of the sender's pending mail requests, the one the item
        fits (the newest for 'it')."""
        mine = [
            r
            for r in self.courier.requests.values()
            if r.source == "mail"
            and not r.ended
            and (r.address or "").lower() == str(mail["sender"]).lower()
            and matches(r, data[1])
        ]
        if not mine:
            self._say(mail, text="I have no job of yours that this could be about.")
            return "no such request"
        r = mine[-1]
        if data[0] == "CANCEL":
            self.courier.cancel_request(r.id)
            self.notified.add(r.id)
            self._say(mail, text=f"OK. I will not deliver {item_text(r)}.")
            return f"cancelled {r.id}"
        reading = res["readings"][0] if res["readings"] else {}
        changes: dict[str, Any] = {}
        deadline = (reading.get("times") or {}).get("deadline")
        if deadline:
            changes["deadline"] = self.calendar.sim_time(deadline)
        try:
            dest = (reading.get("refs") or {}).get("destination")
            if dest:
                changes["to"] = place_of(dest, self.km)
            self.courier.revise_request(r.id, changes)
        except (JobError, ValueError) as exc:
            self._say(mail, text=f"I can't change that job: {exc}.")
            return f"revision refused {r.id}"
        when = f" before {self.calendar.clock(r.deadline)}" if r.deadline is not None else ""
        self._say(mail, text=f"OK. I will deliver {item_text(r)} to {place_text(r.to, self.km)}{when}.")
        return f"revised {r.id}"

    def _inform(self, mail: dict[str, Any], reading: dict[str, Any]) -> str:
        state = (
            reading["data"][1] if isinstance(reading.get("data"), list) and len(reading["data"]) > 1 else []
        )
        times = reading.get("times") or {}
        person = (reading.get("refs") or {}).get("person")
        if state and state[0] in ("OUT-OF", "AWAY") and person and times.get("end"):
            back = self.calendar.sim_time(times["end"])
            self.absent[person] = back
            self.journal({"type": "absence", "person": person, "until": back})
            self.trace("belief", person=person, absent_until=round(back, 1), clock=times.get("end_clock"))
            self._say(
                mail,
                term=f"(AND (OK) (HOLDS (BACK (THE PERSON (NAME {person.upper()}))) "
                f"(AT-TIME (TIME {self.calendar.clock(back)}))))",
            )
            self._check_absences()
            return f"absent {person}"
        self._say(mail, text="OK. Thank you for telling me.")
        return "noted"

    def _status(self, mail: dict[str, Any]) -> str:
        mine = [
            r
            for r in self.courier.requests.values()
            if (r.address or "").lower() == str(mail["sender"]).lower()
        ]
        lines = [
            f"- {item_text(r)} to {place_text(r.to, self.km)}: {r.status}" for r in mine if r.item != "?"
        ]
        self._say(mail, text="Your jobs:\n" + "\n".join(lines) if lines else "I have no job of yours.")
        return "status"

    # ------------------------------------------------------------------ beliefs about people
    def _check_absences(self) -> None:
        """A job that needs an absent person before its deadline cannot be done: it fails now, and
        the sender hears why."""
        for person, back in self.absent.items():
            if back <= self.ip.now:
                continue
            theirs = {o["name"] for o in self.km.objects if o.get("owner") == person}
            for r in list(self.courier.requests.values()):
                phase = self.ip.state.get(r.id, "to-be-acquired")
                needed = (r.at in theirs and phase == "to-be-acquired") or (
                    r.to in theirs and phase != "delivered"
                )
                if r.ended or not needed or r.deadline is None or r.deadline >= back:
                    continue
                self._failure_reasons[r.id] = self._absence_reasons(person, back)
                self.courier.fail_request(
                    r.id, f"{person} is away until {self.calendar.clock(back)}", person=person
                )

    def _absence_reasons(self, person: str, back: float) -> list[str]:
        reasons = []
        room = self.km.place(person).room
        door = f"DOOR-{room}-STATE"
        if door in self.ip.fluents and self.ip.fluents[door].value == "closed":
            role = str(self.km.rooms.get(room, {}).get("role") or "")
            name = f"(FUNCTION {role.upper()})" if role and role != "office" else f"(NUMBER {room})"
            reasons.append(f"(HOLDS (CLOSED (THE ROOM {name})))")
        reasons.append(
            f"(HOLDS (AWAY (THE PERSON (NAME {person.upper()}))) (UNTIL (TIME {self.calendar.clock(back)})))"
        )
        return reasons

    # ------------------------------------------------------------------ mail out
    def _say(
        self, mail: dict[str, Any], *, term: str | None = None, text: str = "", examples: bool = False
    ) -> None:
        subject = str(mail.get("subject") or "your mail")
        self._send(
            str(mail["sender"]),
            subject if subject.lower().startswith("re:") else f"Re: {subject}",
            str(mail.get("message_id") or ""),
            term=term,
            text=text,
            examples=examples,
        )

    def _send(
        self,
        to: str,
        subject: str,
        in_reply_to: str = "",
        *,
        term: str | None = None,
        text: str = "",
        examples: bool = False,
        question: Question | None = None,
        notifies: str | None = None,
    ) -> None:
        """EXECUTE-SPEECH-ACT :EMAIL through the journaled outbox (see the module docstring).

        `question`: the question this mail asks (its state is journaled with the mail, and an
        answer may refer to the mail's Message-ID); `notifies`: the request whose end this mail
        reports (one record: the mail and the fact that it was said)."""
        self._mails_said += 1
        rec = {
            "type": "mail-out",
            "n": self._mails_said,
            "to": to,
            "subject": subject,
            "in_reply_to": in_reply_to,
            "term": term,
            "text": text,
            "examples": examples,
            "question": question.id if question else None,
            "asks": asdict(question) if question else None,
            "notifies": notifies,
            "answers": None if notifies else self._answering,
        }
        self.journal(rec)
        self._hand_over(rec)

    def _hand_over(self, rec: dict[str, Any]) -> None:
        self.outbox[rec["n"]] = rec
        self.channel.say(
            rec["to"],
            rec["subject"],
            rec["in_reply_to"],
            term=rec["term"],
            text=rec["text"],
            examples=rec["examples"],
            done=lambda message_id, n=rec["n"]: self._mail_sent(n, message_id),
        )

    def _mail_sent(self, n: int, message_id: str) -> None:
        rec = self.outbox.pop(n, None)
        if rec is None:
            return
        self.journal({"type": "mail-sent", "n": n, "message_id": message_id})
        q = self.questions.get(rec["question"] or "")
        if q is not None:
            q.asked.append(message_id)
            self._save_question(q)

    def _request_saved(self, r: Request) -> None:
        """Completion and failure of every mail request are mailed to its sender (once)."""
        if (
            r.source != "mail"
            or r.status not in ("delivered", "failed")
            or r.id in self.notified
            or not r.address
        ):
            return
        self.notified.add(r.id)
        what, where = item_text(r), place_text(r.to, self.km)
        subject = f"Your job {r.id}: {'done' if r.status == 'delivered' else 'failed'}"
        if r.status == "delivered":
            self._send(
                r.address,
                subject,
                notifies=r.id,
                text=(
                    f"I have delivered {what} to {where} at "
                    f"{self.calendar.clock(r.delivered_at or self.ip.now)}."
                ),
            )
            return
        reasons = self._failure_reasons.pop(r.id, [])
        if r.term and reasons:
            self._send(r.address, subject, term=f"(FAILED {r.term} {' '.join(reasons)})", notifies=r.id)
        else:
            self._send(
                r.address, subject, text=f"I could not deliver {what} to {where}: {r.reason}.", notifies=r.id
            )

    # ------------------------------------------------------------------ the journal
    def _save_question(self, q: Question) -> None:
        self.journal({"type": "question", "question": asdict(q)})

    def restore(self, records: list[dict[str, Any]]) -> None:
        """Take back what a previous run of the controller journaled (after `Courier.restore`); a
        record of the dialogue that does not fit is counted in `dropped_records` and skipped."""
        fit = [rec for rec in records if _fits(rec)]
        self.dropped_records = len(records) - len(fit)
        records = fit
        self.handled.update({r.mail: f"request {r.id}" for r in self.courier.requests.values() if r.mail})
        self.handled.update({rec["id"]: rec["outcome"] for rec in records if rec.get("type") == "mail"})
        said: dict[int, dict[str, Any]] = {}
        for rec in records:
            kind = rec.get("type")
            if kind == "question":
                q = Question(**rec["question"])
                self.questions[q.id] = q
            elif kind == "absence":
                self.absent[rec["person"]] = float(rec["until"])
            elif kind == "mail-out" and (rec.get("answers") is None or rec["answers"] in self.handled):
                said[rec["n"]] = (
                    rec  # (a mail said while answering a mail whose outcome is lost is said anew)
                )
                if rec.get("notifies"):
                    self.notified.add(rec["notifies"])
                if rec.get("asks"):
                    q = Question(**rec["asks"])
                    self.questions[q.id] = q
            elif kind == "mail-sent":
                said.pop(rec["n"], None)
        self.notified |= {
            r.id
            for r in self.courier.requests.values()
            if r.ended and r.status not in ("delivered", "failed")
        }
        self._mails_said = max(
            [self._mails_said, *(rec["n"] for rec in records if rec.get("type") == "mail-out")]
        )
        for rec in said.values():  # in the order they were said
            self.trace("mail-resumed", to=rec["to"], subject=rec["subject"])
            self._hand_over(rec)
        if any(q.open for q in self.questions.values()):
            self.ip.fluents["NEW-EMAIL?"].set(True)


def _fits(rec: Any) -> bool:
    """Whether a journal record of the dialogue has the shape `restore` reads (others pass)."""
    try:
        kind = rec.get("type")
        if kind == "mail":
            return isinstance(rec["id"], str) and isinstance(rec["outcome"], str)
        if kind == "question":
            return isinstance(Question(**rec["question"]).id, str)
        if kind == "absence":
            return isinstance(rec["person"], str) and isinstance(float(rec["until"]), float)
        if kind == "mail-out":
            asks = rec.get("asks")
            return (
                isinstance(rec["n"], int)
                and isinstance(rec["to"], str)
                and (asks is None or bool(Question(**asks)))
            )
        if kind == "mail-sent":
            return isinstance(rec["n"], int)
        return True
    except (AttributeError, KeyError, TypeError, ValueError):
        return False
