"""The module event loop and the shared clock."""

import threading
import time

from tcx.clock import Clock, max_extrapolation, tick_period
from tcx.loop import EventLoop


def run_loop(loop: EventLoop) -> threading.Thread:
    th = threading.Thread(target=loop.run, daemon=True)
    th.start()
    return th


def test_posted_work_runs_on_the_loop_thread_in_order():
    loop = EventLoop()
    seen: list[tuple[int, str]] = []
    th = run_loop(loop)
    for i in range(100):
        loop.post(lambda i=i: seen.append((i, threading.current_thread().name)))
    time.sleep(0.1)
    loop.stop()
    th.join(1)
    assert [i for i, _ in seen] == list(range(100))
    assert all(name == th.name for _, name in seen)


def test_latest_slot_keeps_only_the_newest_pending_item():
    loop = EventLoop()
    seen: list[int] = []
    for i in range(50):  # loop not yet running: all 50 pile up in one slot
        loop.post_latest("scan", lambda i=i: seen.append(i))
    th = run_loop(loop)
    time.sleep(0.05)
    loop.stop()
    th.join(1)
    assert seen == [49]


def test_timers_fire_in_order_and_can_be_cancelled():
    loop = EventLoop()
    seen: list[str] = []
    loop.call_later(0.06, lambda: seen.append("late"))
    loop.call_later(0.02, lambda: seen.append("early"))
    t = loop.call_later(0.04, lambda: seen.append("cancelled"))
    t.cancel()
    th = run_loop(loop)
    time.sleep(0.15)
    loop.stop()
    th.join(1)
    assert seen == ["early", "late"]


def test_a_failing_handler_does_not_stop_the_loop():
    loop = EventLoop()
    seen: list[int] = []
    loop.post(lambda: 1 / 0)
    loop.post(lambda: seen.append(1))
    th = run_loop(loop)
    time.sleep(0.05)
    loop.stop()
    th.join(1)
    assert seen == [1] and loop.errors == 1


def test_sim_clock_extrapolates_with_the_achieved_speed_and_stalls_when_ticks_stop():
    clock = Clock(mode="sim")
    clock.update(100.0, speed=20.0)
    time.sleep(0.02)
    t = clock.now()
    assert 100.3 < t < 101.3
    time.sleep(0.2)  # beyond max_extrapolation(20) = 0.06 wall s: time stands still without ticks
    assert clock.now() == 100.0 + max_extrapolation(20.0) * 20.0
    assert abs(clock.wall_delay(10.0) - 0.5) < 1e-9


def test_ticks_come_every_tenth_of_a_sim_second_within_10_to_50_a_wall_second():
    assert [tick_period(s) for s in (0.5, 1.0, 2.0, 5.0, 20.0, 1000.0)] == [0.1, 0.1, 0.05, 0.02, 0.02, 0.02]
    assert tick_period(float("nan")) == tick_period(0.0) == 0.02
    # a stalled world: time runs on for three tick periods at most (x1: 0.3 sim s, x40: 2.4 sim s)
    assert abs(max_extrapolation(1.0) - 0.3) < 1e-12
    assert abs(max_extrapolation(40.0) * 40.0 - 2.4) < 1e-9


def test_at_x1_sim_time_stands_still_three_tick_periods_after_the_last_tick():
    clock = Clock(mode="sim")
    clock.update(50.0, speed=1.0, requested=1.0)
    time.sleep(0.45)
    assert abs(clock.now() - 50.3) < 1e-9


def test_paused_clock_stands_still():
    clock = Clock(mode="sim")
    clock.update(5.0, speed=10.0, paused=True)
    time.sleep(0.02)
    assert clock.now() == 5.0
