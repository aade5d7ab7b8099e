"""Language benchmark: time to interpret a mail (clean the body, parse it with the Earley
grammar, resolve its references against the A-wing map), over typical mails.

Prints median and p95 per mail (wall and CPU time) and PASS/MISS against the target:
parsing a mail takes ≤ 10 ms median.

    .venv/bin/python bench/nl.py [--rounds N]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from maps.satd import SatdMap
from modules.nl_server.examples import examples
from modules.nl_server.interpreter import Interpreter, Mail
from modules.nl_server.normalize import clean_body
from modules.nl_server.terms import person, robot

TARGET_MS = 10.0
SENDER, ROBOT = person("wolfram"), robot()
MAILS = [
    (
        "wolfram",
        "Could you please bring the yellow book on the desk in room a-120 to the library before 12:30",
    ),
    (
        "wolfram",
        "Hi Rhino,\n\nput the red letter on the meeting table in room "
        "A-111 on Michael's desk in room A-120.\n\nThanks,\nWolfram",
    ),
    ("wolfram", "deliver the green book from the librarian's desk in room A-110 to the desk in A-113"),
    ("librarian", "I will be out of the library for 45 minutes"),
    ("librarian", "Could you bring the book on the desk in room A-120 to the library"),
    ("librarian", "Michael's desk"),
    ("librarian", "the first one"),
    ("michael", "My door is closed until 3"),
    ("michael", "Bring me the blue folder from Hanno's office within ten minutes."),
    ("jan", "Forget the green book."),
    ("jan", "Deliver it before 11 instead."),
    ("oleg", "Where is the red letter?"),
    ("hanno", "OK, thanks!"),
    ("dieter", "Please deliver the book on the shelf in the library to Oleg"),
    ("wolfram", "bring the stapler to michael"),
    ("wolfram", "The weather is nice today."),
] + [("wolfram", e) for e in examples()]


def percentile(values: list[float], q: float) -> float:
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=20)
    rounds = ap.parse_args().rounds
    interp = Interpreter(SatdMap.load().objects())
    mails = [Mail(f"{s}@a-wing.local", "Delivery", b, "Fri, 24 Oct 1997 10:03:57") for s, b in MAILS]
    for m in mails:  # warm-up: lazily built lexer and parser tables
        interp.interpret(m)
    wall: list[float] = []
    cpu: list[float] = []
    parse_only: list[float] = []
    for _ in range(rounds):
        for m in mails:
            w0, c0 = time.perf_counter(), time.process_time()
            interp.interpret(m)
            wall.append((time.perf_counter() - w0) * 1000)
            cpu.append((time.process_time() - c0) * 1000)
            p0 = time.perf_counter()
            interp.parser.parse(clean_body(m.body)[0], SENDER, ROBOT)
            parse_only.append((time.perf_counter() - p0) * 1000)
    med = statistics.median(wall)
    print(f"mails: {len(mails)} x {rounds} rounds")
    print(
        f"interpret per mail (wall): median {med:.2f} ms, "
        f"p95 {percentile(wall, 0.95):.2f} ms, max {max(wall):.2f} ms"
    )
    print(
        f"interpret per mail (cpu):  median {statistics.median(cpu):.2f} ms, "
        f"p95 {percentile(cpu, 0.95):.2f} ms"
    )
    print(
        f"parse only (wall):         median {statistics.median(parse_only):.2f} ms, "
        f"p95 {percentile(parse_only, 0.95):.2f} ms"
    )
    print(f"target: median <= {TARGET_MS:.0f} ms: {'PASS' if med <= TARGET_MS else 'MISS'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
