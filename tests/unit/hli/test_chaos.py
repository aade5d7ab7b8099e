"""`rhino chaos`'s decisions: random times at the asked rate, every module in turn, one fault at a time."""

import pytest

from rhino_cli.chaos import Chaos

MODULES = ["colli", "planner", "localization", "hli"]


def drive(chaos: Chaos, until: float, step: float = 0.5) -> list[tuple[float, str, str]]:
    """Sim time passes; every victim is back half a sim second after its kill."""
    out, t = [], 0.0
    while t < until:
        pending = chaos.pending
        if pending is not None and t >= pending.t + 0.5:
            chaos.back(wall=t, hli_latency=0.4)
        decision = chaos.due(
            t, set(MODULES) if chaos.pending is None else set(MODULES) - {chaos.pending.module}
        )
        if decision:
            chaos.killed(t, *decision, pid=1000 + len(out), wall=t)
            out.append((t, *decision))
        t += step
    return out


def test_the_rate_is_kills_per_sim_minute():
    kills = drive(Chaos(MODULES, rate=3, seed=1), until=1800)
    assert 80 <= len(kills) <= 95  # one about every 20 sim s over 30 sim min
    gaps = [b[0] - a[0] for a, b in zip(kills, kills[1:])]
    assert (
        min(gaps) >= 10 - 0.5 and max(gaps) <= 30 + 0.5 and len(set(gaps)) > 5
    )  # random, within 0.5-1.5 x 20 s


def test_every_module_has_its_turn_before_one_is_hit_again():
    kills = drive(Chaos(MODULES, rate=6, seed=2), until=600)
    for i in range(0, len(kills) - len(MODULES), len(MODULES)):
        assert sorted(k[1] for k in kills[i : i + len(MODULES)]) == sorted(MODULES)


def test_one_fault_at_a_time():
    chaos = Chaos(MODULES, rate=60, seed=3)
    first = chaos.due(5.0, set(MODULES))
    chaos.killed(5.0, *first, pid=1, wall=5.0)
    assert chaos.due(100.0, set(MODULES)) is None  # the victim is not back yet
    chaos.back(wall=6.0, hli_latency=0.5)
    assert chaos.due(100.0, set(MODULES) - {"planner"}) is None  # a module of the list is down
    assert chaos.due(100.0, set(MODULES)) is not None


def test_mixed_signals_but_the_hli_is_never_stopped_and_the_same_seed_repeats():
    a, b = (
        drive(Chaos(MODULES, rate=6, sig="mixed", seed=4), 900),
        drive(Chaos(MODULES, rate=6, sig="mixed", seed=4), 900),
    )
    assert a == b
    assert {s for _t, _m, s in a} == {"KILL", "STOP"}
    assert all(s == "KILL" for _t, m, s in a if m == "hli")


def test_duration_and_count_end_the_run():
    assert drive(Chaos(MODULES, rate=6, seed=5, start=100.0, duration=120.0), 1000)[-1][0] < 220.0
    assert len(drive(Chaos(MODULES, rate=6, seed=5, count=3), 1000)) == 3


def test_the_summary_reports_how_long_victims_took():
    chaos = Chaos(MODULES, rate=6, seed=6, count=2)
    drive(chaos, 1000)
    s = chaos.summary()
    assert s["kills"] == s["survived"] == 2 and s["not_back"] == []
    assert s["back_after"] == {"median": 0.5, "max": 0.5} and s["hli_restart_latency"]["max"] == 0.4


@pytest.mark.parametrize(
    "kwargs, error",
    [
        ({"modules": ["world"]}, "never killed"),
        ({"modules": ["router", "colli"]}, "never"),
        ({"rate": 0}, "positive"),
        ({"sig": "HUP"}, "signal"),
        ({"modules": []}, "no module"),
    ],
)
def test_bad_arguments_are_a_clear_error(kwargs, error):
    args = {"modules": MODULES, "rate": 3.0, **kwargs}
    with pytest.raises(ValueError, match=error):
        Chaos(args.pop("modules"), **args)
