"""Tours about one topic: the exhibits of a topic, and an unknown topic named with the known ones."""

from __future__ import annotations

import pytest

from maps.satd import SatdMap
from src_agent.tours.topics import UnknownTopic, exhibits_about, topics

M = SatdMap.load("museum")


def test_exhibits_about_a_topic_in_map_order() -> None:
    steam = exhibits_about("steam-engines", M.exhibits)
    assert steam[0] == "newcomen-engine" and len(steam) == 5
    assert exhibits_about("  Computing ", M.exhibits) == [
        "hollerith-tabulator",
        "eniac-panel",
        "transistor",
        "apple-ii",
    ]
    assert sum(len(exhibits_about(t, M.exhibits)) for t in topics(M.exhibits)) == 23


def test_an_unknown_topic_names_the_known_ones() -> None:
    with pytest.raises(UnknownTopic, match="'dinosaurs'.*steam-engines, electricity, transport") as err:
        exhibits_about("dinosaurs", M.exhibits)
    assert isinstance(err.value, ValueError) and "computing" in err.value.known
