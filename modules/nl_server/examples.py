"""Sentences the robot understands: what it sends people whose mail it could not parse."""

from __future__ import annotations

EXAMPLES = (
    "Could you please bring the yellow book on Michael's desk in room A-120 to the library before 12:30?",
    "Put the red letter on the meeting table in room A-111 on Dieter's desk.",
    "Deliver the green book from the librarian's desk to Jan's desk within 30 minutes.",
    "Bring me the blue folder from Hanno's office.",
    "Get the red letter from the meeting table and put it on Jan's desk by 3.",
    "Forget the green book.",
    "Deliver it before 11:00 instead.",
    "I will be out of the library for 45 minutes.",
    "My door is closed until 15:00.",
    "Where is the red letter?",
)


def examples() -> list[str]:
    return list(EXAMPLES)
