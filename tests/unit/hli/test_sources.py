"""The HLI believes a heartbeat or a configuration only from the module's own key, naming it,
from its own process."""

from __future__ import annotations

from hypothesis import given
from hypothesis import strategies as st

from modules.hli.sources import SourceCheck
from tcx.messages import ModuleConfig, Status


def beat(name: str, pid: int) -> Status:
    return Status(name=name, seq=1, state="running", pid=pid, lag=0.0, uptime=1.0)


def test_a_heartbeat_is_believed_from_the_modules_own_key_and_process_only() -> None:
    check = SourceCheck()
    # its process not known yet: the key and name checks alone
    assert check.refuse_heartbeat(beat("colli", 4242), "colli") is None
    check.learn("colli", 4242)
    assert check.refuse_heartbeat(beat("colli", 4242), "colli") is None
    forged = check.refuse_heartbeat(beat("colli", 1), "colli")
    assert forged == "a heartbeat of colli from pid 1 (colli runs as pid 4242)"
    elsewhere = check.refuse_heartbeat(beat("colli", 4242), "planner")
    assert elsewhere == "a heartbeat naming 'colli' on 'planner''s key"
    assert check.refused["heartbeat"] == {"colli": 1, "planner": 1}
    check.learn("colli", 5000)  # restarted: the old process's heartbeats are not believed any more
    assert check.refuse_heartbeat(beat("colli", 4242), "colli") is not None
    assert check.refuse_heartbeat(beat("colli", 5000), "colli") is None
    check.learn("colli", None)  # not running: back to the key and name checks
    assert check.refuse_heartbeat(beat("colli", 1), "colli") is None


@given(st.text(max_size=20), st.integers(min_value=-(2**31), max_value=2**31), st.text(max_size=20))
def test_any_heartbeat_gets_a_verdict_and_only_a_matching_one_is_believed(
    name: str, pid: int, key: str
) -> None:
    check = SourceCheck()
    check.learn("colli", 4242)
    verdict = check.refuse_heartbeat(beat(name, pid), key)
    assert (verdict is None) == (name == key and (name != "colli" or pid == 4242))


def test_a_configuration_is_believed_from_the_modules_own_key_and_process_only() -> None:
    check = SourceCheck()
    check.learn("localization", 4242)
    own = ModuleConfig(module="localization", config={"pose": [1.0, 2.0, 0.0]}, pid=4242)
    assert check.refuse_config(own, "localization") is None
    forged = ModuleConfig(module="localization", config={"pose": [18.0, 2.0, 0.0]}, pid=1)
    assert check.refuse_config(forged, "localization") == (
        "a config of localization from pid 1 (localization runs as pid 4242)"
    )
    assert check.refuse_config(own, "colli") == "a config naming 'localization' on 'colli''s key"
    assert check.refused == {"heartbeat": {}, "config": {"localization": 1, "colli": 1}}
