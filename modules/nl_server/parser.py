"""Sentences → terms, with the Earley parser of grammar.lark (book §3.1.2, step 2).

The grammar is ambiguous where English is ("put the letter on the desk in room A-120": is
the desk in the room, or is the letter to be put in the room?). Lark returns every reading
(`ambiguity="explicit"`); each becomes a term or fails its semantic checks, and among the
sensible ones the parser takes, deliberately, the one whose object description is the
shortest: the first "on"/"in" after "put" says where the item goes. Equal terms from
different trees are one reading.

For speed, a sentence is first parsed from the part of the grammar its words point to
(requests, states, questions, answers) and only when that fails from the whole grammar,
which also gives the error message. Bad input of any kind gives a `ParseFailure` with a
reason a person can act on, never another exception.

Before parsing, typing errors are repaired against the grammar's own vocabulary (its literal
words and word classes) and the names of the people the robot knows (`normalize.Speller`);
after it, the sentences of the mail are joined into the jobs they give (discourse.py).
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Iterable
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path
from typing import Any

from lark import Lark, Token, Tree
from lark.exceptions import (
    LarkError,
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
    VisitError,
)
from lark.lexer import PatternStr

from modules.nl_server.discourse import combine
from modules.nl_server.normalize import MAX_SENTENCES, MAX_TEXT, Speller, sentences
from modules.nl_server.semantics import SemanticError, Semantics
from modules.nl_server.terms import Term, is_designator, name_of

log = logging.getLogger(__name__)
GRAMMAR = Path(__file__).with_name("grammar.lark")
MAX_TOKENS = 400  # the robot parses its own questions, one reading per option
MAX_READINGS = 64  # trees expanded from one sentence's parse forest

_VERBS = frozenset(
    "deliver take carry move transport send return bring get fetch put place lay leave "
    "pick grab collect drop go drive head".split()
)
_CANCEL = frozenset("forget cancel mind abort skip need".split())
_SEARCH = frozenset("find look search locate lost misplaced".split())
_CHAIN = frozenset("and then go drive head".split())
_STATE = frozenset("will am is are be stays can could".split())
_HINTS = frozenset(
    "was probably maybe perhaps possibly might may should must think left lost misplaced percent".split()
)
_QUERY_START = frozenset("where what is are".split())
_TOUR = frozenset("tour show".split())
# Word classes open to any word (names, numbers): not a vocabulary to correct typing errors to.
_OPEN_CLASSES = frozenset({"NAME", "NUMBER", "TIME", "ROOM"})


class ParseFailure(ValueError):
    """A sentence the robot does not understand; the message says why."""


@dataclass
class ParseResult:
    """The content of a mail: one term (AND of several sentences), or None with a reason."""

    term: Term | None
    sentences: list[str] = field(default_factory=list)
    reason: str = ""


@lru_cache(maxsize=1)
def grammar() -> Lark:
    """The compiled grammar (once per process: compiling takes a few hundred ms)."""
    return Lark(
        GRAMMAR.read_text(),
        parser="earley",
        lexer="basic",
        ambiguity="explicit",
        start=["start", "request_s", "chain_s", "find_s", "state_s", "query_s", "answer_s", "tour_s"],
        ordered_sets=False,
    )


class Parser:
    def __init__(self, known_names: Iterable[str] = (), keep: Iterable[str] = ()) -> None:
        """`known_names`: the people (and the robot) the mail may name; `keep`: other words to
        read as written, never repaired (the museum's topic words)."""
        self.lark = grammar()
        self.known_names = {n.lower() for n in known_names}
        self.keep = {w.lower() for w in keep}
        self.speller = speller(self.lark, self.known_names, self.keep)

    def parse(self, text: str, speaker: Term, addressee: Term) -> ParseResult:
        """All sentences of `text` (a cleaned mail body): greetings dropped, 'OK' kept only alone."""
        if not text.strip():
            return ParseResult(None, [], "the mail has no text")
        if len(text) > MAX_TEXT:
            return ParseResult(
                None,
                [],
                f"the mail is too long for me ({len(text)} characters); I understand one short sentence",
            )
        parts = sentences(text, self.speller)
        if len(parts) > MAX_SENTENCES:
            return ParseResult(
                None, parts, f"the mail has {len(parts)} sentences; I understand one request at a time"
            )
        terms: list[Term] = []
        for sentence in parts:
            try:
                terms.append(self.parse_sentence(sentence, speaker, addressee))
            except ParseFailure as exc:
                return ParseResult(None, parts, str(exc))
        content = [t for t in terms if t.head != "NOISE"]
        meaningful = combine([t for t in content if t.head != "OK"]) or content[:1]
        if not meaningful:
            return ParseResult(None, parts, "the mail only greets me; it asks or tells me nothing")
        return ParseResult(meaningful[0] if len(meaningful) == 1 else Term("AND", tuple(meaningful)), parts)

    def parse_sentence(self, sentence: str, speaker: Term, addressee: Term) -> Term:
        """One normalized sentence → its term; raises `ParseFailure`."""
        words = sentence.split()
        if not words:
            raise ParseFailure("the sentence is empty")
        if len(words) > MAX_TOKENS:
            raise ParseFailure(f"the sentence is too long ({len(words)} words); please write a shorter one")
        first = _start_for(words)
        if first != "start":
            try:
                return self._best(self.lark.parse(sentence, start=first), speaker, addressee)
            except (UnexpectedInput, ParseFailure):
                pass
        try:
            tree = self.lark.parse(sentence, start="start")
        except UnexpectedInput as exc:
            raise ParseFailure(self._explain(exc, words)) from None
        except LarkError as exc:  # any other grammar-engine error is still "not understood"
            raise ParseFailure(f'I could not understand "{sentence}" ({type(exc).__name__})') from None
        return self._best(tree, speaker, addressee)

    def _best(self, tree: Tree, speaker: Term, addressee: Term) -> Term:
        readings: dict[Term, tuple[tuple[int, int], bool, str]] = {}
        errors: list[str] = []
        for reading in _expand(tree):
            try:
                term = Semantics(speaker, addressee).transform(reading)
            except VisitError as exc:
                if not isinstance(
                    exc.orig_exc, SemanticError
                ):  # a bug in a semantic action: say so, keep running
                    log.warning("semantic action %s failed", exc.rule, exc_info=exc.orig_exc)
                    raise ParseFailure(
                        f"I could not understand the sentence ({type(exc.orig_exc).__name__})"
                    ) from None
                errors.append(str(exc.orig_exc))
                continue
            readings.setdefault(term, (_preference(term), term.head == "NOISE", str(term)))
        if not readings:
            raise ParseFailure(errors[0] if errors else "I could not understand the sentence")
        best = min(readings, key=lambda t: readings[t])
        name = name_of(best)
        if name is not None and self.known_names and name not in self.known_names:
            raise ParseFailure(f'I do not know the word "{name}"')  # a lone unknown word is no answer
        return best

    def _explain(self, exc: UnexpectedInput, words: list[str]) -> str:
        sentence = " ".join(words)
        if isinstance(exc, UnexpectedCharacters):
            bad = sentence[exc.pos_in_stream :].split(" ", 1)[0]
            return f'I could not read the word "{bad}"'
        unknown = self._unknown(sentence)
        if unknown:
            listed = ", ".join(f'"{w}"' for w in dict.fromkeys(unknown))
            return f'I do not know the word{"s" if len(set(unknown)) > 1 else ""} {listed} (in "{sentence}")'
        if isinstance(exc, UnexpectedEOF) or (isinstance(exc, UnexpectedToken) and exc.token.type == "$END"):
            return f'the sentence "{sentence}" stops before it is complete'
        token: Token = exc.token  # type: ignore[attr-defined]
        done = sentence[: token.start_pos].strip()
        if not done:
            return f'I could not understand "{sentence}"'
        return f'I understood "{done}" but not what follows: "{sentence[token.start_pos :]}"'

    def _unknown(self, sentence: str) -> list[str]:
        """Words the grammar reads only as names, and that name no one the robot knows."""
        try:
            tokens = list(self.lark.lex(sentence))
        except LarkError:
            return []
        known = self.known_names | self.keep
        return [str(t) for t in tokens if t.type == "NAME" and str(t) not in known]


def speller(lark: Lark, names: Iterable[str], keep: Iterable[str] = ()) -> Speller:
    """The typing-error repair of a grammar: its literal words, its closed word classes, the names
    (and `keep`, words that are never repaired)."""
    words, classes = set(), []
    for t in lark.terminals:
        if isinstance(t.pattern, PatternStr):
            words.add(t.pattern.value)
        elif t.name not in _OPEN_CLASSES:
            classes.append(t.pattern.value)
    return Speller(words, classes, names, keep)


def _start_for(words: list[str]) -> str:
    """The part of the grammar a sentence's words point to; 'start' when unsure."""
    ws = set(words)
    if ws & _TOUR:
        return "tour_s"
    if "mean" in ws or words[0] in _QUERY_START:
        return "query_s"
    if ws & _SEARCH or ("need" in ws and not ws & _VERBS and "not" not in ws):
        return "find_s"
    if (words[0] == "i" and ws & _STATE) or (ws & _HINTS and not ws & _VERBS):
        return "state_s"
    if ws & _VERBS and ws & _CHAIN:
        return "chain_s"
    if ws & _VERBS or ws & _CANCEL:
        return "request_s"
    if ws & _STATE:
        return "state_s"
    return "answer_s"


def _expand(tree: Any) -> list[Any]:
    """Every tree of a parse forest (its `_ambig` nodes unfolded), at most MAX_READINGS."""
    if not isinstance(tree, Tree):
        return [tree]
    if tree.data == "_ambig":
        out: list[Any] = []
        for child in tree.children:
            out.extend(_expand(child))
        return out[:MAX_READINGS]
    options = [_expand(c) for c in tree.children]
    if all(len(o) == 1 and o[0] is c for o, c in zip(options, tree.children)):
        return [tree]
    return [
        Tree(tree.data, list(combo)) for combo in itertools.islice(itertools.product(*options), MAX_READINGS)
    ]


def _preference(term: Term) -> tuple[int, int]:
    """Smaller is preferred: fewer clauses (a hint said of the request's place is no hint), then
    the total size of the item descriptions of the deliveries."""
    clauses = len(term.args) if term.head == "AND" else 1
    items = [t.args[0] for t in term.walk() if t.head == "LOC" and len(t.args) == 2]
    return clauses, sum(i.size() for i in items if isinstance(i, Term) and is_designator(i))
