"""The event loop's hand-off: a post wakes a sleeping loop at once, and no post is ever lost."""

from __future__ import annotations

import threading
import time

from tcx.loop import EventLoop


def running(loop: EventLoop) -> threading.Thread:
    th = threading.Thread(target=loop.run, daemon=True)
    th.start()
    return th


def test_posts_carry_their_arguments_and_latest_slots_too():
    loop = EventLoop()
    seen: list = []
    loop.post(seen.append, 1)
    loop.post(lambda a, b: seen.append(a + b), 2, 3)
    for i in range(5):
        loop.post_latest("slot", seen.append, 10 + i)
    loop.post(loop.stop)
    loop.run()
    assert seen == [1, 5, 14]


def test_a_post_wakes_a_sleeping_loop_without_waiting_for_its_timer():
    loop = EventLoop()
    loop.call_later(60.0, lambda: None)  # the loop sleeps until then, unless woken
    th = running(loop)
    try:
        for _ in range(20):
            time.sleep(0.01)  # the loop is asleep now
            done = threading.Event()
            t0 = time.monotonic()
            loop.post(done.set)
            assert done.wait(1.0)
            assert time.monotonic() - t0 < 0.5
    finally:
        loop.stop()
        th.join(1.0)


def test_an_earlier_timer_added_from_another_thread_wakes_the_loop():
    loop = EventLoop()
    loop.call_later(60.0, lambda: None)
    th = running(loop)
    try:
        time.sleep(0.02)
        fired = threading.Event()
        t0 = time.monotonic()
        loop.call_later(0.05, fired.set)
        assert fired.wait(2.0) and time.monotonic() - t0 < 1.0
    finally:
        loop.stop()
        th.join(1.0)


def test_no_post_is_lost_or_reordered_when_many_threads_post_to_a_loop_that_sleeps_and_wakes():
    loop = EventLoop()
    th = running(loop)
    seen: dict[int, list[int]] = {t: [] for t in range(4)}
    done = threading.Event()
    total = 4 * 3000

    def poster(t: int) -> None:
        for i in range(3000):
            loop.post(seen[t].append, i)
            if i % 500 == 0:
                time.sleep(0.002)  # let the loop run dry and fall asleep now and then

    posters = [threading.Thread(target=poster, args=(t,)) for t in range(4)]
    for p in posters:
        p.start()
    for p in posters:
        p.join()
    loop.post(done.set)
    try:
        assert done.wait(5.0), {t: len(v) for t, v in seen.items()}
        assert sum(len(v) for v in seen.values()) == total
        assert all(v == list(range(3000)) for v in seen.values())
    finally:
        loop.stop()
        th.join(1.0)


def test_stop_wakes_a_loop_asleep_without_timers():
    loop = EventLoop()
    th = running(loop)
    time.sleep(0.02)
    loop.stop()
    th.join(1.0)
    assert not th.is_alive()
