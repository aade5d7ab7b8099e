"""Exhibits by topic: a visitor may ask for a tour about one topic ("show me the steam engines").

Topics are the words of the map's exhibits (`topic:`), compared without case or surrounding
blanks; a topic no exhibit has is an `UnknownTopic`, which names the known ones so that the
answer to the visitor (or the operator) can offer them.
"""

from __future__ import annotations

from collections.abc import Mapping

from maps.satd import Exhibit


class UnknownTopic(ValueError):
    """A tour request for a topic that no exhibit of the museum is about."""

    def __init__(self, topic: str, known: list[str]) -> None:
        super().__init__(f"unknown topic {topic!r}: the exhibits are about {', '.join(known) or 'nothing'}")
        self.topic = topic
        self.known = known


def topics(exhibits: Mapping[str, Exhibit]) -> list[str]:
    """The museum's topics, in the order of their first exhibit on the map."""
    return list(dict.fromkeys(e.topic for e in exhibits.values()))


def exhibits_about(topic: str, exhibits: Mapping[str, Exhibit]) -> list[str]:
    """The names of the exhibits about `topic`, in map order; `UnknownTopic` if there are none."""
    wanted = topic.strip().lower()
    names = [name for name, e in exhibits.items() if e.topic.lower() == wanted]
    if not names:
        raise UnknownTopic(topic, topics(exhibits))
    return names
