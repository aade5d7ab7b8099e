"""The top-level plan's restarts: backed off, and a repeated failure reported once with its count."""

from __future__ import annotations

from src_agent.restarts import BACKOFF, STABLE_AFTER, RestartBackoff


def test_failures_at_once_back_off_and_are_reported_once_per_streak():
    reports: list[tuple[str, dict]] = []
    b = RestartBackoff(lambda kind, **d: reports.append((kind, d)))
    now, delays = 0.0, []
    for _ in range(10):  # each plan fails as soon as it starts
        delays.append(b.ended("top-level plan failed: :unreachable", now, now))
        now += delays[-1]
    assert delays == [*BACKOFF, BACKOFF[-1], BACKOFF[-1], BACKOFF[-1]]
    assert reports == [("failure", {"reason": "top-level plan failed: :unreachable", "restart": True})]
    b.ended("top-level plan failed: :other", now, now)  # another reason ends the streak: its count is said
    kinds = [k for k, _ in reports]
    assert kinds == ["failure", "failure-repeated", "failure"] and reports[1][1]["count"] == 10


def test_a_plan_that_ran_stably_forgets_the_back_off_and_closes_the_streak():
    reports: list[tuple[str, dict]] = []
    b = RestartBackoff(lambda kind, **d: reports.append((kind, d)))
    for _ in range(3):
        b.ended("x", 0.0, 0.0)
    b.running(10.0, 10.0 + STABLE_AFTER)
    assert [k for k, _ in reports] == ["failure", "failure-repeated"] and reports[1][1]["count"] == 3
    assert b.ended("x", 100.0, 200.0) == BACKOFF[0]
