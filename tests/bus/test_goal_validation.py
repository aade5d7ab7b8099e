"""Action goals with unknown or ill-typed arguments are refused with a reason (defect 5).

active_localization ran goals with arguments it does not know; buttons_server's `wait_press`
with `timeout: NaN` never expired.
"""

from __future__ import annotations

import math
import threading
from typing import Any

import pytest

from tcx.actions import ActionClient
from tcx.messages import ActionResult
from tests.support import spawn, terminate, wait_until

WALL = {"RHINO_CLOCK": "wall"}


@pytest.fixture(scope="module")
def servers(router):
    procs = [spawn("-m", f"modules.{name}", env=WALL) for name in ("buttons_server", "active_localization")]
    yield procs
    for p in procs:
        terminate(p)


def results(
    client: ActionClient, goals: list[dict[str, Any]], wait: float = 3.0
) -> list[ActionResult | None]:
    """Send every goal; the result of each within `wait` s (None: still running)."""
    got: dict[int, ActionResult] = {}
    done = threading.Event()
    ids = []
    for i, args in enumerate(goals):

        def store(res: ActionResult, i: int = i) -> None:
            got[i] = res
            if len(got) == len(goals):
                done.set()

        ids.append(client.send_goal(args, store))
    done.wait(wait)
    for goal_id in ids:
        client.cancel(goal_id)
    return [got.get(i) for i in range(len(goals))]


def test_wait_press_refuses_timeouts_and_times_it_cannot_wait_for(servers, test_bus):
    wait_until(lambda: "buttons_server" in test_bus.alive_modules(0.3), 15.0, "buttons_server alive")
    client = ActionClient(test_bus, "buttons_server", "wait_press")
    assert client.wait_server(5.0)
    bad = [
        {"colours": [], "timeout": math.nan},
        {"colours": [], "timeout": math.inf},
        {"colours": [], "timeout": -1.0},
        {"colours": [], "timeout": 1e9},
        {"colours": [], "timeout": "10"},
        {"colours": [], "timeout": 1.0, "since": math.nan},
        {"colours": [], "timeout": 1.0, "since": -math.inf},
        {"colours": [["red"]], "timeout": 1.0},
        {"colours": [], "timeout": 1.0, "colors": ["red"]},
    ]
    for args, res in zip(bad, results(client, [*bad, {"colours": ["red"], "timeout": 0.2}])):
        assert res is not None and res.status == "failed" and res.reason.startswith("rejected: "), (args, res)
    reasons = [r.reason for r in results(client, bad[:1] + bad[5:6] + bad[-1:])]
    assert "timeout must be a number of sim seconds in [0, 3600]" in reasons[0]
    assert "since must be a finite sim time" in reasons[1]
    assert "unknown arguments ['colors']" in reasons[2]
    (ok,) = results(client, [{"colours": ["red"], "timeout": 0.2}])
    assert ok is not None and ok.status == "failed" and ok.reason == "timeout"  # a good goal still runs


def test_localize_refuses_unknown_and_ill_typed_arguments(servers, test_bus):
    wait_until(
        lambda: "active_localization" in test_bus.alive_modules(0.3), 20.0, "active_localization alive"
    )
    client = ActionClient(test_bus, "active_localization", "localize")
    assert client.wait_server(5.0)
    bad = [
        {"max_steps": 3, "globl": True},
        {"max_steps": "3"},
        {"max_steps": 3.0},
        {"max_steps": 1000},
        {"max_steps": True},
        {"global": 1},
    ]
    out = results(client, bad)
    for args, res in zip(bad, out):
        assert res is not None and res.status == "failed" and res.reason.startswith("rejected: "), (args, res)
    assert "unknown arguments ['globl']" in out[0].reason and "max_steps" in out[0].reason
    assert "max_steps must be an integer between 0 and 50" in out[1].reason
    assert "global must be true or false" in out[5].reason
