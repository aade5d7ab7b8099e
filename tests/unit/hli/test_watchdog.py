"""The HLI's restart decisions: crash, hang, back-off, budget."""

from modules.hli.watchdog import BACKOFF, BUDGET, START_CHECK, START_LIMIT, Watchdog


def up(w, name, t):
    w.on_alive(name, True, t)
    w.on_heartbeat(name, t)


def test_a_crash_is_restarted_at_once_and_latency_is_measured():
    w = Watchdog(["colli"])
    up(w, "colli", 0.0)
    w.on_alive("colli", False, 10.0)
    assert w.tick(10.01) == [("restart", "colli")]
    assert w.tick(10.02) == []  # not twice
    w.on_alive("colli", True, 10.8)
    s = w.summary()["colli"]
    assert s["state"] == "up" and s["restarts"] == 1 and abs(s["last_restart_latency"] - 0.8) < 1e-9


def test_a_hang_is_a_stale_heartbeat_with_a_live_token():
    w = Watchdog(["planner"], hang_after=3.0)
    up(w, "planner", 0.0)
    for t in (1.0, 2.0):
        w.on_heartbeat("planner", t)
        assert w.tick(t) == []
    assert w.tick(5.1) == [("kill", "planner"), ("restart", "planner")]
    assert w.health["planner"].state == "restarting"


def test_repeated_crashes_back_off_then_fail_over_budget():
    w = Watchdog(["laser"])
    up(w, "laser", 0.0)
    t, restarts = 1.0, []
    for _ in range(BUDGET + 3):
        w.on_alive("laser", False, t)
        acts = []
        for _ in range(200):  # advance until the watchdog acts
            acts = w.tick(t)
            if acts:
                break
            t += 0.1
        restarts.append((t, acts))
        if acts == [("failed", "laser")]:
            break
        w.on_alive("laser", True, t + 0.2)
        t += 0.3
    gaps = [b[0] - a[0] for a, b in zip(restarts, restarts[1:])]
    assert gaps[-2] >= BACKOFF[2] - 0.05  # later restarts wait longer
    assert restarts[-1][1] == [("failed", "laser")]
    assert w.summary()["laser"]["state"] == "failed"


def test_a_module_that_stays_up_forgets_its_back_off():
    w = Watchdog(["map"])
    up(w, "map", 0.0)
    w.on_alive("map", False, 1.0)
    w.tick(1.0)
    w.on_alive("map", True, 1.5)
    w.on_heartbeat("map", 20.0)  # stable for long
    w.on_alive("map", False, 21.0)
    assert w.tick(21.0) == [("restart", "map")]  # no back-off delay


def test_a_slow_start_is_checked_not_killed_and_an_exit_while_starting_is_restarted():
    w = Watchdog(["colli"])
    up(w, "colli", 0.0)
    w.on_alive("colli", False, 1.0)
    assert w.tick(1.0) == [("restart", "colli")]
    assert w.tick(1.0 + START_CHECK + 0.1) == [
        ("check", "colli")
    ]  # no token yet: is the process still running?
    assert w.tick(1.0 + START_CHECK + 0.2) == []  # asked once per START_CHECK
    assert w.health["colli"].state == "restarting" and w.health["colli"].restarts == 1
    w.on_alive("colli", True, 9.0)  # a loaded machine: it came after 8 s, and was left alone
    assert w.summary()["colli"]["state"] == "up" and w.summary()["colli"]["last_restart_latency"] == 8.0
    w.on_alive("colli", False, 30.0)
    w.tick(30.0)
    w.tick(30.0 + START_CHECK + 0.1)
    w.on_exited("colli", 30.0 + START_CHECK + 0.2)  # supervisord: the process died while starting
    assert ("restart", "colli") in w.tick(30.0 + START_CHECK + 2.0)


def test_a_restarted_module_that_never_shows_its_token_is_restarted_after_the_start_limit():
    w = Watchdog(["planner"])
    up(w, "planner", 0.0)
    w.on_alive("planner", False, 1.0)
    w.tick(1.0)
    t, acts = 1.0, []
    while ("restart", "planner") not in acts:
        t += 0.5
        acts = w.tick(t)
    assert t > 1.0 + START_LIMIT


def test_the_recorder_is_watched_only_when_the_system_records():
    """A program supervisord starts only on a switch (the recorder, `--record`) is never "down"
    in a system started without it: the HLI does not watch it and chaos does not wait for it."""
    from modules import registry

    assert not registry.started("recorder", {"RHINO_RECORD": "false"})
    assert registry.started("recorder", {"RHINO_RECORD": "true"})
    assert registry.started("colli", {}) and registry.started("a_test_module", {})
