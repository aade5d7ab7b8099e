"""From a mail body to the sentences the grammar reads.

Mail carries more than the one sentence the robot understands: greetings, quoted earlier
mail, signatures, "please". `clean_body` keeps the writer's own text (and, separately, what
they quoted: a reply quotes the robot's question). `sentences` splits it and turns each
sentence into the grammar's tokens: lower case, "'s" split off, contractions expanded (also
written without the apostrophe: "dont"), "12.30" and "3pm" as times, "80%" as "80 percent",
number words before units as digits, politeness words dropped, and typing errors repaired
(`Speller`: a word the grammar does not know becomes the one word of its vocabulary a single
edit away — "teh" → "the", "pleas" → "please", "libary" → "library").
"""

from __future__ import annotations

import re
from collections.abc import Iterable

MAX_TEXT = 5000  # characters of a body's own text: short messages, or a question of the robot quoted
MAX_SENTENCES = 12

_SIG_CUT = re.compile(r"^(--\s*|_{5,}|-{3,}\s*original message\s*-*|sent from my .*)$", re.I)
_ATTRIBUTION = re.compile(r"^on .{0,200}wrote:\s*$", re.I)
_CLOSING = re.compile(
    r"^(thanks|thank you|many thanks|thx|cheers|best|best wishes|best regards|regards|kind regards|"
    r"greetings|yours|yours truly|sincerely|bye|ciao)\b[\s,.!]*([A-Za-z][\w.-]*[\s,.]*){0,3}$",
    re.I,
)
_NAME_LINE = re.compile(r"^([A-Z][a-zA-Z.-]*\s*){1,3}[,.]?$")
# A closing after the last sentence, on its line: "... by 11? Cheers, Wolfram"
_LAST_CLOSING = re.compile(
    r"(?<=[.!?;])\s*(thanks|thank you|many thanks|thx|cheers|best|regards|bye|ciao)\b"
    r"[\s,.!]*([A-Za-z][\w.-]*[\s,.!]*){0,2}$",
    re.I,
)

_ADDRESS = re.compile(r"\S+@\S+|https?://\S+|www\.\S+")
_CONTRACTIONS = [
    (re.compile(r"\bcan't\b|\bcannot\b"), "can not"),
    (re.compile(r"\bwon't\b"), "will not"),
    (re.compile(r"n't\b"), " not"),
    (re.compile(r"'ll\b"), " will"),
    (re.compile(r"\bi'm\b"), "i am"),
    (re.compile(r"'re\b"), " are"),
    (re.compile(r"'ve\b"), " have"),
    (re.compile(r"\bi'd\b"), "i would"),
    (re.compile(r"\bo'clock\b"), "oclock"),
    (re.compile(r"\blet's\b"), "let us"),
    (re.compile(r"\b(ca|wo|do|does|did|is|are|was|could|would|should)nt\b"), r"\1 not"),
    (re.compile(r"\bca not\b"), "can not"),
    (re.compile(r"\bwo not\b"), "will not"),
    (re.compile(r"\bim\b"), "i am"),
    (re.compile(r"\bits\b"), "it 's"),
    (re.compile(r"\bu\b"), "you"),  # chat shorthand
    (re.compile(r"\bur\b"), "your"),
]
_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"', "`": "'", "\u00b4": "'"})
NOISE_WORDS = frozenset({"please", "pls", "plz", "kindly"})
_ORDINALS = {"1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth"}
_UNITS = {"minute", "minutes", "min", "mins", "hour", "hours", "hr", "hrs"}
_TIME_PREPS = {"before", "by", "until", "till", "at", "past"}
_COUNTED = _UNITS | {"am", "pm", "oclock", "percent"}
_SMALL = {
    w: i
    for i, w in enumerate(
        "zero one two three four five six seven eight nine "
        "ten eleven twelve thirteen fourteen fifteen sixteen "
        "seventeen eighteen nineteen".split()
    )
}
_TENS = {w: 10 * i for i, w in enumerate("twenty thirty forty fifty sixty seventy eighty ninety".split(), 2)}
NUMBER_WORDS = frozenset(_SMALL) | frozenset(_TENS)
MAX_SPELL = 15  # longer words are not corrected (and cost nothing)


def clean_body(body: str, sender_name: str = "") -> tuple[str, str]:
    """(the writer's own text as one line, the text they quoted) of a mail body."""
    own: list[str] = []
    quoted: list[str] = []
    for line in body.replace("\r\n", "\n").replace("\r", "\n").split("\n"):
        stripped = line.strip()
        if _SIG_CUT.match(stripped):
            break
        if stripped.startswith(">"):
            quoted.append(stripped.lstrip("> "))
        elif not _ATTRIBUTION.match(stripped):
            own.append(stripped)
    while own and not own[-1]:
        own.pop()
    while len([line for line in own if line]) > 1:
        last = own[-1]
        before = next((line for line in reversed(own[:-1]) if line), "")
        if not last or _CLOSING.match(last):
            own.pop()
        elif (_NAME_LINE.match(last) and _CLOSING.match(before)) or _signed(last, sender_name):
            own.pop()  # a signature: "Thanks,\nWolfram", "wolfram"
        else:
            break
    return _LAST_CLOSING.sub("", " ".join(line for line in own if line)), " ".join(quoted)


def _signed(line: str, sender_name: str) -> bool:
    """A line of at most three words with the sender's name: "wolfram", "- Wolfram B."."""
    words = re.findall(r"[a-z]+", line.lower())
    return bool(sender_name) and 0 < len(words) <= 3 and sender_name.lower() in words


class Speller:
    """Repairs typing errors against a vocabulary: the grammar's words and the names it knows.

    A word it does not know becomes the one vocabulary word a single edit away (a letter left
    out, added, changed, or two swapped), swaps first — "deks" is "desk" rather than "desks".
    Short words are easily another word by one edit, so a word of three letters is only
    unswapped ("teh"); one shorter, or with two equally near words ("gren": green or grey?),
    stays as written, and the parser reports it. A name with an "s" is a possessive written
    without its apostrophe ("jans desk")."""

    def __init__(
        self,
        words: Iterable[str],
        classes: Iterable[str] = (),
        names: Iterable[str] = (),
        keep: Iterable[str] = (),
    ) -> None:
        self.names = frozenset(names)
        self.words = frozenset(words) | self.names | NOISE_WORDS  # "pleas" is "please" (then dropped)
        patterns = [f"(?:{c})" for c in classes]
        self.classes = re.compile("|".join(patterns)) if patterns else None
        self.keep = frozenset(keep) | NUMBER_WORDS
        self._memo: dict[str, str] = {}

    def known(self, word: str) -> bool:
        return word in self.words or bool(self.classes and self.classes.fullmatch(word))

    def correct(self, word: str) -> str:
        """The word as meant: itself, a vocabulary word, or "<name> 's"."""
        if word in self._memo:
            return self._memo[word]
        fixed = word
        if word[-1:] == "s" and word[:-1] in self.names:
            fixed = word[:-1] + " 's"
        elif (
            3 <= len(word) <= MAX_SPELL and word.isalpha() and word not in self.keep and not self.known(word)
        ):
            swapped = {word[:i] + word[i + 1] + word[i] + word[i + 2 :] for i in range(len(word) - 1)}
            for candidates in (swapped, _edits(word) if len(word) > 3 else set()):
                found = sorted(c for c in candidates if c != word and self.known(c))
                if found:
                    fixed = found[0] if len(found) == 1 else word
                    break
        if len(self._memo) < 4096:
            self._memo[word] = fixed
        return fixed


def _edits(word: str) -> set[str]:
    """Every word one letter left out, changed or added away from `word`."""
    letters = "abcdefghijklmnopqrstuvwxyz"
    splits = [(word[:i], word[i:]) for i in range(len(word) + 1)]
    return (
        {a + b[1:] for a, b in splits if b}
        | {a + c + b[1:] for a, b in splits if b for c in letters}
        | {a + c + b for a, b in splits for c in letters}
    )


def sentences(text: str, speller: Speller | None = None) -> list[str]:
    """The normalized token strings of each sentence of `text` (empty ones left out)."""
    text = _ADDRESS.sub(" ", text.translate(_QUOTES).lower())
    text = re.sub(r"\b([ap])\.m\.", r"\1m", text)
    text = re.sub(r"(?<![\d:.])(\d{1,2})[.:](\d{2})(?![\d:.])", r"\1:\2", text)  # 12.30 -> 12:30
    parts = re.split(r"(?<!\d)[.!?;]+|[.!?;]+(?!\d)", text)
    return [s for s in (normalize(part, speller) for part in parts) if s]


def normalize(sentence: str, speller: Speller | None = None) -> str:
    """One sentence as the grammar's space-separated tokens."""
    s = sentence.lower().translate(_QUOTES).replace("%", " percent ")
    for pattern, repl in _CONTRACTIONS:
        s = pattern.sub(repl, s)
    s = re.sub(r"(\w)'s\b", r"\1 's", s)
    s = re.sub(r"(\d)(am|pm)\b", r"\1 \2", s)
    s = re.sub(r"\b([a-z]+|\d+)-(minutes?|mins?|hours?|hrs?)\b", r"\1 \2", s)  # "a ten-minute tour"
    s = re.sub(r"[^a-z0-9:' -]+", " ", s)
    words: list[str] = []
    for w in s.split():
        if w == "'s":
            words.append(w)
            continue
        for part in w.replace("'", " ").split():  # quotes around quoted sentences, stray apostrophes
            part = part.strip("-:")
            for word in speller.correct(part).split() if speller is not None else [part]:
                if word not in NOISE_WORDS:
                    words.append(_ORDINALS.get(word, word))
    return " ".join(_numbers(words))


def _numbers(words: list[str]) -> list[str]:
    """Number words as digits where they count minutes or name an hour: 'ten minutes', 'by eleven'."""
    out: list[str] = []
    i = 0
    while i < len(words):
        value, used = _number_at(words, i)
        if used:
            after = words[i + used] if i + used < len(words) else ""
            before = out[-1] if out else ""
            if after in _COUNTED or before in _TIME_PREPS or out[-2:] == ["quarter", "to"]:
                out.append(str(value))
                i += used
                continue
        out.append(words[i])
        i += 1
    return out


def _number_at(words: list[str], i: int) -> tuple[int, int]:
    """(value, words used) of a number word phrase at i: 'forty five', 'forty-five', 'ten'."""
    w = words[i]
    if w in _SMALL:
        return _SMALL[w], 1
    head, _, tail = w.partition("-")
    if head in _TENS:
        if tail in _SMALL and 0 < _SMALL[tail] < 10:
            return _TENS[head] + _SMALL[tail], 1
        if not tail and i + 1 < len(words) and words[i + 1] in _SMALL and 0 < _SMALL[words[i + 1]] < 10:
            return _TENS[head] + _SMALL[words[i + 1]], 2
        if not tail:
            return _TENS[head], 1
    return 0, 0
