"""Tour requests: topics, budgets, a press of a button, mail ("Please give a tour about steam
engines, 10 minutes") through the NEW-EMAIL adaptor, and a travel-time table that is damaged."""

from __future__ import annotations

from typing import Any

import pytest

from modules.nl_server.interpreter import Interpreter as NlInterpreter
from modules.nl_server.interpreter import Mail
from src_agent.adaptors.new_email import NewEmailAdaptor
from src_agent.dialogue.jobs import Calendar
from src_agent.rpl import Interpreter
from src_agent.tours.topics import UnknownTopic
from src_agent.tours.travel_times import TravelTimes
from tests.unit.guide.models import SATD, Museum


def museum(tmp_path, **kw) -> Museum:
    m = Museum(tmp_path / "travel-times.sqlite", **kw).start()
    m.ip.run_until(1.0)
    return m


def test_an_unknown_topic_is_refused_with_the_known_ones(tmp_path):
    m = museum(tmp_path)
    with pytest.raises(UnknownTopic) as refused:
        m.guide.request_tour(topic="dinosaurs")
    assert "steam-engines" in str(refused.value) and "computing" in str(refused.value)
    assert m.guide.tours() == [] and not m.kinds("tour-requested")
    tid = m.guide.request_tour(topic="Steam Engines", budget_s=300)  # as people write it
    assert m.guide.tour(tid)["topic"] == "steam-engines"


@pytest.mark.parametrize("budget", [0, -10, 7200, float("nan"), "long", True])
def test_a_budget_must_be_a_sensible_number_of_seconds(tmp_path, budget):
    m = museum(tmp_path)
    with pytest.raises(ValueError, match="budget_s"):
        m.guide.request_tour(budget_s=budget)


def test_a_tour_about_a_topic_presents_only_its_exhibits(tmp_path):
    m = museum(tmp_path)
    tour = m.run_until_ended(m.guide.request_tour(topic="steam-engines", budget_s=600))
    steam = {n for n, e in SATD.exhibits.items() if e.topic == "steam-engines"}
    assert tour["exhibits"] and set(tour["exhibits"]) <= steam and tour["budget"] == 600


def test_a_press_of_a_free_button_asks_for_a_tour_while_the_guide_is_idle(tmp_path):
    m = museum(tmp_path)
    tid = m.guide.button_pressed("red")
    assert tid is not None and m.guide.tour(tid)["source"] == "button"
    m.ip.run_until(20.0)
    assert m.guide.button_pressed("blue") is None  # touring: no second tour
    m.run_until_ended(tid)
    with_buttons = m.ip.valves["BUTTONS"]
    m.ip.spawn(with_valve_held())  # somebody else holds the buttons
    m.ip.run_until(m.ip.now + 1.0)
    assert with_buttons.holder.value is not None and m.guide.button_pressed("red") is None


def with_valve_held():
    from src_agent.rpl import wait_time, with_valve

    return with_valve("BUTTONS", wait_time(100.0))


def test_a_corrupt_travel_time_table_is_rebuilt_and_the_guide_keeps_guiding(tmp_path):
    db = tmp_path / "travel-times.sqlite"
    db.write_bytes(b"this is not an SQLite file" * 100)
    with pytest.warns(RuntimeWarning, match="travel-times.sqlite"):
        times = TravelTimes.for_map(SATD, db)
    m = Museum(db, times=times).start()
    tour = m.run_until_ended(m.guide.request_tour())
    assert tour["ended"] == "completed" and times.rebuilt and times.examples() == len(tour["exhibits"]) + 1


# ---------------------------------------------------------------- mail


class MuseumMail:
    """INTERPRET-SPEECH-ACT and the replies, with the language server's own classes (no bus)."""

    def __init__(self, ip: Interpreter) -> None:
        self.ip, self.nl = ip, NlInterpreter(SATD.objects(), "minerva")
        self.sent: list[dict[str, Any]] = []

    def interpret(self, mail, date, context, done):
        m = Mail(mail["sender"], mail.get("subject", ""), mail["body"], date, mail.get("message_id", ""))
        self.ip.post(done, self.nl.interpret(m).to_dict("minerva"), None)

    def say(self, to, subject, in_reply_to="", *, term=None, text="", examples=False, done=None):
        self.sent.append({"to": to, "subject": subject, "text": text, "term": term})
        if done is not None:
            self.ip.post(done, f"<out{len(self.sent)}@museum.local>")

    def ack(self, mail_id):
        pass


def mailed(tmp_path, body: str) -> tuple[Museum, MuseumMail]:
    m = Museum(tmp_path / "travel-times.sqlite")
    channel = MuseumMail(m.ip)
    dialogue = NewEmailAdaptor(m.guide, channel, Calendar(10 * 3600), lambda _rec: None, tours=m.guide)
    m.start()
    m.ip.run_until(1.0)
    dialogue.receive({"id": "mail-1", "sender": "ann@museum.local", "subject": "A tour", "body": body})
    m.ip.run_until(2.0)
    return m, channel


def test_a_mail_asking_for_a_tour_about_steam_engines_of_ten_minutes_becomes_a_tour_request(tmp_path):
    m, channel = mailed(tmp_path, "Please give a tour about steam engines, 10 minutes")
    (tour,) = m.guide.tours()
    assert (tour["topic"], tour["budget"], tour["source"]) == ("steam-engines", 600.0, "mail")
    assert tour["requester"] == "ann@museum.local"
    reply = channel.sent[-1]
    assert (
        reply["to"] == "ann@museum.local" and "tour about steam engines of about 10 minutes" in reply["text"]
    )
    assert "(with-plan-adaptor NEW-EMAIL NEW-EMAIL?" in m.guide.plan_text()  # the dialogue's adaptor


def test_a_mail_about_an_unknown_topic_is_answered_with_the_known_ones(tmp_path):
    m, channel = mailed(tmp_path, "Could you give us a tour about dinosaurs?")
    assert m.guide.tours() == []
    text = channel.sent[-1]["text"]
    assert "dinosaurs" in text and "steam engines" in text and "computing" in text


def test_a_mail_naming_no_topic_is_offered_the_topics_and_one_without_gets_any_tour(tmp_path):
    m, channel = mailed(tmp_path, "Show me the telephone")  # an exhibit, not a topic
    assert m.guide.tours() == [] and "communication" in channel.sent[-1]["text"]
    m2, _ = mailed(tmp_path / "2", "Hello, show us around for 5 minutes. Thanks, Bob")
    (tour,) = m2.guide.tours()
    assert tour["topic"] is None and tour["budget"] == 300.0


def test_the_guide_takes_no_deliveries(tmp_path):
    m = museum(tmp_path)
    with pytest.raises(ValueError, match="tour guide"):
        m.guide.add_request({"item": "red-letter", "at": "charger", "to": "central-area"})
    rejected = m.guide.record_rejected({"from": "bob@museum.local", "mail": "m-7"}, "no deliveries")
    assert m.guide.requests[rejected.id].status == "rejected"


def test_a_restarted_guide_takes_its_tours_back_from_the_journal(tmp_path):
    from src_agent.journal import MemoryJournal

    journal = MemoryJournal()
    m = Museum(tmp_path / "travel-times.sqlite")
    m.guide.journal = journal.append
    m.start()
    done = m.run_until_ended(m.guide.request_tour(topic="computing", budget_s=200))
    running = m.guide.request_tour()
    waiting = m.guide.request_tour(topic="transport")
    m.ip.run_until(m.ip.now + 60.0)  # the controller dies during the second tour
    again = Museum(tmp_path / "travel-times.sqlite")
    assert again.guide.recover(journal.replay()) == 3
    tours = {t["id"]: t for t in again.guide.tours()}
    assert tours[done["id"]] == done
    assert tours[running]["ended"] == "cancelled" and tours[running]["duration"] is None
    assert tours[waiting]["status"] == "waiting"
    again.start()
    assert again.run_until_ended(waiting)["ended"] == "completed"
    assert again.guide.request_tour() == "tour-4"
