"""From a mail body to the sentences the grammar reads.

Mail carries more than the one sentence the robot understands: greetings, quoted earlier
mail, signatures, "please". `clean_body` keeps the writer's own text (and, separately, what
they quoted: a reply quotes the robot's question). `sentences` splits it and turns each
sentence into the grammar's tokens: lower case, "'s" split off, contractions expanded,
"12.30" and "3pm" as times, number words before units as digits, politeness words dropped.
"""

from __future__ import annotations

import re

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
]
_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"', "`": "'", "\u00b4": "'"})
_NOISE_WORDS = {"please", "pls", "plz", "kindly"}
_ORDINALS = {"1st": "first", "2nd": "second", "3rd": "third", "4th": "fourth", "5th": "fifth"}
_UNITS = {"minute", "minutes", "min", "mins", "hour", "hours", "hr", "hrs"}
_TIME_PREPS = {"before", "by", "until", "till", "at"}
_SMALL = {
    w: i
    for i, w in enumerate(
        "zero one two three four five six seven eight nine "
        "ten eleven twelve thirteen fourteen fifteen sixteen "
        "seventeen eighteen nineteen".split()
    )
}
_TENS = {"twenty": 20, "thirty": 30, "forty": 40, "fifty": 50, "sixty": 60, "ninety": 90}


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
        elif _NAME_LINE.match(last) and (
            _CLOSING.match(before) or (sender_name and sender_name.lower() in last.lower())
        ):
            own.pop()  # a signature: "Thanks,\nWolfram"
        else:
            break
    return " ".join(line for line in own if line), " ".join(quoted)


def sentences(text: str) -> list[str]:
    """The normalized token strings of each sentence of `text` (empty ones left out)."""
    text = _ADDRESS.sub(" ", text.translate(_QUOTES).lower())
    text = re.sub(r"\b([ap])\.m\.", r"\1m", text)
    text = re.sub(r"(?<![\d:.])(\d{1,2})[.:](\d{2})(?![\d:.])", r"\1:\2", text)  # 12.30 -> 12:30
    return [s for s in (normalize(part) for part in re.split(r"(?<!\d)[.!?;]+|[.!?;]+(?!\d)", text)) if s]


def normalize(sentence: str) -> str:
    """One sentence as the grammar's space-separated tokens."""
    s = sentence.lower().translate(_QUOTES)
    for pattern, repl in _CONTRACTIONS:
        s = pattern.sub(repl, s)
    s = re.sub(r"(\w)'s\b", r"\1 's", s)
    s = re.sub(r"(\d)(am|pm)\b", r"\1 \2", s)
    s = re.sub(r"[^a-z0-9:' -]+", " ", s)
    words: list[str] = []
    for w in s.split():
        if w == "'s":
            words.append(w)
            continue
        for part in w.replace("'", " ").split():  # quotes around quoted sentences, stray apostrophes
            part = part.strip("-:")
            if part and part not in _NOISE_WORDS:
                words.append(_ORDINALS.get(part, part))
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
            if after in _UNITS or after in ("am", "pm", "oclock") or before in _TIME_PREPS:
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
