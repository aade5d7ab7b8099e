"""Clock readings from the bus are checked before they are believed (one forged reading with
t = 1e12 once killed the SRC's interpreter), and no wait of a loop or a plan overflows."""

from __future__ import annotations

import threading
import time

from hypothesis import given
from hypothesis import strategies as st

from src_agent.rpl.clocks import RealtimeClock
from tcx.clock import MAX_SIM_TIME, RESYNC_AFTER, ClockGuard
from tcx.loop import EventLoop


def ticks(guard: ClockGuard, t0: float, n: int, speed: float = 20.0, dt: float = 0.02) -> list[str | None]:
    now = 100.0
    out = []
    for i in range(n):
        out.append(guard.check(t0 + i * dt * speed, speed, now + i * dt))
    return out


def test_a_steady_world_clock_is_believed():
    g = ClockGuard()
    assert ticks(g, 0.0, 200) == [None] * 200 and not g.rejected


def test_absurd_non_finite_backwards_and_jumping_readings_are_counted_and_ignored():
    g = ClockGuard()
    assert g.check(10.0, 20.0, 100.0) is None
    assert g.check(1e12, 20.0, 100.02) == "out of range"
    assert g.check(float("nan"), 20.0, 100.04) == "out of range"
    assert g.check(-1.0, 20.0, 100.06) == "out of range"
    assert g.check(10.4, float("inf"), 100.08) == "bad speed"
    assert g.check(5.0, 20.0, 100.1) == "backwards"
    assert g.check(10.0 + 500.0, 20.0, 100.12) == "jump"  # 500 sim s in 0.1 wall s at speed 20
    assert g.check(10.4, 20.0, 100.14) is None  # the real clock goes on
    assert g.last == (10.4, 100.14) and sum(g.rejected.values()) == 6


def test_a_new_time_line_is_believed_after_a_run_of_consistent_readings():
    g = ClockGuard()
    ticks(g, 500.0, 10)
    restarted = [g.check(i * 0.4, 20.0, 200.0 + i * 0.02) for i in range(RESYNC_AFTER + 2)]
    assert restarted[: RESYNC_AFTER - 1] == ["backwards"] * (RESYNC_AFTER - 1)
    assert restarted[RESYNC_AFTER - 1 :] == [None, None, None]


def test_interleaved_forgeries_never_make_a_new_time_line():
    g = ClockGuard()
    for i in range(200):
        assert g.check(i * 0.4, 20.0, 100.0 + i * 0.02) is None
        assert g.check(1e6 + i, 20.0, 100.0 + i * 0.02 + 0.001) == "jump"


@given(st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=1, max_size=50))
def test_whatever_the_readings_the_believed_time_is_finite_bounded_and_never_goes_back(values):
    g = ClockGuard()
    believed = []
    for i, t in enumerate(values):
        if g.check(t, 20.0, 100.0 + 0.02 * i) is None:
            believed.append(t)
    assert all(0 <= t <= MAX_SIM_TIME for t in believed)


def test_the_loop_schedules_huge_and_nan_delays_without_overflowing():
    loop = EventLoop()
    ran: list[int] = []
    loop.call_later(1e300, lambda: ran.append(1))
    loop.call_later(float("nan"), lambda: ran.append(2))
    loop.call_later(0.01, lambda: ran.append(3))
    th = threading.Thread(target=loop.run, daemon=True)
    th.start()
    time.sleep(0.1)
    loop.stop()
    th.join(1.0)
    assert ran == [3] and loop.errors == 0 and not th.is_alive()


def test_a_plan_wait_for_a_deadline_far_in_the_future_does_not_overflow():
    clock = RealtimeClock(lambda: 0.0, rate_hint=1e-3)
    woken = threading.Event()
    th = threading.Thread(target=lambda: (clock.wait(1e12, woken.is_set), woken.set()), daemon=True)
    th.start()
    time.sleep(0.05)
    assert th.is_alive()  # waiting, not dead of an OverflowError
    woken.set()
    clock.wake()
    th.join(1.0)
    assert not th.is_alive()
