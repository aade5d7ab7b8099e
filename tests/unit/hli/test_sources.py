"""The HLI believes a heartbeat only from the module's own key, naming it, from its own process."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from modules.hli.heartbeats import HeartbeatCheck
from tcx.messages import Status


def beat(name: str, pid: int) -> Status:
    return Status(name=name, seq=1, state="running", pid=pid, lag=0.0, uptime=1.0)


def test_a_heartbeat_is_believed_from_the_modules_own_key_and_process_only() -> None:
    check = HeartbeatCheck()
    assert check.refuse(beat("colli", 4242), "colli") is None  # its process not known yet: key and name
    check.learn("colli", 4242)
    assert check.refuse(beat("colli", 4242), "colli") is None
    assert (
        check.refuse(beat("colli", 1), "colli") == "a heartbeat of colli from pid 1 (colli runs as pid 4242)"
    )
    assert check.refuse(beat("colli", 4242), "planner") == "a heartbeat naming 'colli' on 'planner''s key"
    assert check.refused == {"colli": 1, "planner": 1}
    check.learn("colli", 5000)  # restarted: the old process's heartbeats are not believed any more
    assert check.refuse(beat("colli", 4242), "colli") is not None
    assert check.refuse(beat("colli", 5000), "colli") is None
    check.learn("colli", None)  # not running: back to the key and name checks
    assert check.refuse(beat("colli", 1), "colli") is None


@given(st.text(max_size=20), st.integers(min_value=-(2**31), max_value=2**31), st.text(max_size=20))
def test_any_heartbeat_gets_a_verdict_and_only_a_matching_one_is_believed(
    name: str, pid: int, key: str
) -> None:
    check = HeartbeatCheck()
    check.learn("colli", 4242)
    verdict = check.refuse(beat(name, pid), key)
    assert (verdict is None) == (name == key and (name != "colli" or pid == 4242))
