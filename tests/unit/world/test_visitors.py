"""Museum visitors (world/visitors.py): seeded, on schedule, in free space, drawn to the robot,
and seen by its sensors."""

from __future__ import annotations

import math

import numpy as np
import pytest

from maps import b21
from maps.satd import SatdMap
from world.scenario import parse_scenario
from world.sim import World
from world.visitors import HEIGHT, KEEP, RADIUS, THINK, Visitors

SCHEDULE = '[["10:00", 4], ["12:00", 15], ["15:00", 8]]'


def crowd(
    museum: SatdMap, seed: int = 1, clock: str = "12:00", attracted: float = 0.3, schedule: str = SCHEDULE
):
    sc = parse_scenario(
        f'name: t\nmap: museum\nclock: "{clock}"\n'
        f"visitors: {{attracted: {attracted}, schedule: {schedule}}}\n",
        "t",
        museum,
    )
    assert sc.visitors is not None
    v = Visitors(museum, sc.visitors, seed=seed)
    v.populate(0.0, sc.clock_seconds)
    return v, sc.clock_seconds


def run(v: Visitors, clock0: int, seconds: float, robot=lambda t: (20.0, 8.5, 0.0, 0.0), each=None) -> None:
    """Step the visitors alone, one decision at a time, with a robot given by sim time."""
    t = v.t_think if v.t_think > -math.inf else 0.0
    end = t + seconds
    while t < end - 1e-9:
        t += THINK
        v.advance(t, clock0 + t, robot(t))
        if each is not None:
            each(t)


def shuttle(t: float) -> tuple[float, float, float, float]:
    """A robot driving back and forth along the hall at 0.5 m/s, between the rows of pillars."""
    x = 10.0 + (t * 0.5) % 40.0
    if x > 30.0:
        return (60.0 - x, 8.5, math.pi, 0.5)
    return (x, 8.5, 0.0, 0.5)


def test_the_same_seed_gives_the_same_crowd_and_another_seed_another(museum):
    def trace(seed: int) -> list[tuple[str, float, float, str]]:
        v, c0 = crowd(museum, seed=seed)
        out: list[tuple[str, float, float, str]] = []
        run(v, c0, 120.0, shuttle, each=lambda _t: out.extend((p.id, p.x, p.y, p.state) for p in v.people))
        return out

    a, b = trace(3), trace(3)
    assert a == b and len(a) > 1000
    assert trace(4) != a


def test_schedule_count_by_time_of_day_repeats_every_day(museum):
    v, _ = crowd(museum)
    setup = v.setup
    at = lambda hhmm: setup.count_at(int(hhmm[:2]) * 3600 + int(hhmm[3:]) * 60)  # noqa: E731
    assert [at(c) for c in ("09:59", "10:00", "11:59", "12:00", "14:59", "15:00", "23:59")] == [
        8,
        4,
        4,
        15,
        15,
        8,
        8,
    ]


def test_the_count_follows_the_schedule_visitors_come_in_and_go_out_at_the_entrance(museum):
    v, c0 = crowd(museum, clock="11:59")
    assert len(v.people) == 4  # at the start, already inside and looking at exhibits
    seen: list[tuple[float, int, int]] = []
    run(v, c0, 100.0, each=lambda t: seen.append((t, len(v.inside()), len(v.people))))
    assert all(n == 4 for t, n, _ in seen if t < 60.0)
    assert max(n for _, n, _ in seen) == 15 and seen[-1][1:] == (15, 15)  # all in within 40 s of noon
    assert v.entered == 11
    ex, ey = v.entrance
    late, c1 = crowd(museum, clock="14:59:30")
    assert len(late.people) == 15
    run(late, c1, 31.0)
    assert len(late.inside()) == 8  # at 15:00 seven turn to the way out
    run(late, c1, 120.0)
    assert len(late.people) == 8 and late.left == 7


def test_visitors_stay_in_free_space_and_never_cross_a_rope(museum):
    v, c0 = crowd(museum, seed=7, attracted=0.5, schedule='[["00:00", 30]]')
    boxes = np.array([(b.x0, b.y0, b.x1, b.y1) for b in museum.boxes() if b.z0 < HEIGHT])
    ropes = np.array([(b.x0, b.y0, b.x1, b.y1) for b in museum.boxes() if b.kind == "barrier"])
    assert len(ropes) == 5
    last: dict[str, tuple[float, float]] = {}
    steps = [0]
    along = np.linspace(0.0, 1.0, 21)[None, :, None]

    def check(t: float) -> None:
        steps[0] += 1
        pos = np.array([(p.x, p.y) for p in v.people])
        mid = v.positions_at(t + THINK / 2)  # where the sensors see them between two decisions
        for xy in (pos, mid):
            dx = np.maximum(
                np.maximum(boxes[None, :, 0] - xy[:, None, 0], 0), xy[:, None, 0] - boxes[None, :, 2]
            )
            dy = np.maximum(
                np.maximum(boxes[None, :, 1] - xy[:, None, 1], 0), xy[:, None, 1] - boxes[None, :, 3]
            )
            assert (dx * dx + dy * dy).min() >= RADIUS * RADIUS
        before = np.array([last.get(p.id, (p.x, p.y)) for p in v.people])
        path = (before[:, None, :] + along * (pos - before)[:, None, :]).reshape(-1, 2)  # moves are <= 0.3 m
        inside = (
            (path[:, None, 0] >= ropes[None, :, 0])
            & (path[:, None, 0] <= ropes[None, :, 2])
            & (path[:, None, 1] >= ropes[None, :, 1])
            & (path[:, None, 1] <= ropes[None, :, 3])
        )
        assert not inside.any()
        last.update({p.id: (p.x, p.y) for p in v.people})

    run(v, c0, 600.0, shuttle, each=check)
    assert steps[0] >= 3000
    assert {p.state for p in v.people} >= {"walking", "viewing"}


def test_attracted_visitors_gather_round_a_standing_robot(museum):
    v, c0 = crowd(museum, seed=2, attracted=1.0, schedule='[["00:00", 12]]')
    robot = (20.0, 8.5, 0.0, 0.0)  # the central area, standing
    closest = [math.inf]

    def note(_t: float) -> None:
        closest[0] = min([closest[0], *(math.hypot(p.x - robot[0], p.y - robot[1]) for p in v.people)])

    run(v, c0, 150.0, lambda _t: robot, each=note)
    gathered = [p for p in v.people if p.state == "gathering" and p.vx == 0.0 and p.vy == 0.0]
    assert len(gathered) >= 6, [(p.id, p.state) for p in v.people]
    for p in gathered:
        assert 1.0 - 0.06 <= math.hypot(p.x - robot[0], p.y - robot[1]) <= 1.8 + 0.06, p
    assert closest[0] >= KEEP - 0.01  # on their way round it, nobody walks into the robot


def test_followers_trail_a_moving_robot_slower_than_it_and_some_step_in_its_way(museum):
    v, c0 = crowd(museum, seed=5, attracted=1.0, schedule='[["00:00", 10]]')
    speeds: list[float] = []  # followers' speed along the robot's way
    blocked: list[str] = []

    def note(t: float) -> None:
        _x, _y, th, _v = shuttle(t)
        speeds.extend(p.vx * math.cos(th) + p.vy * math.sin(th) for p in v.people if p.state == "following")
        blocked.extend(p.id for p in v.people if p.state == "blocking")

    run(v, c0, 60.0, lambda _t: (20.0, 8.5, 0.0, 0.0))  # a crowd gathers first
    run(v, c0, 300.0, shuttle, each=note)
    assert len(speeds) > 100 and max(speeds) < 0.5  # the robot drives at 0.5 m/s: they never overtake it
    assert blocked


def visitor_world(museum: SatdMap, pose: str) -> World:
    text = f"name: t\nmap: museum\nrobot: {{pose: {pose}}}\n"
    text += 'visitors: {attracted: 0, schedule: [["00:00", 1]]}\n'
    return World(museum, parse_scenario(text, "t", museum), seed=0)


def place(world: World, x: float, y: float, state: str = "viewing") -> None:
    """Put the one visitor at (x, y), standing there for a long time (`blocking`: on purpose, it
    does not step aside for the robot)."""
    assert world.visitors is not None
    (p,) = world.visitors.people
    p.x, p.y, p.vx, p.vy, p.state, p.until, p.interest_until = x, y, 0.0, 0.0, state, 1e9, 1e9
    p.goal, p.goal_cell = (x, y), None
    world.visitors.blocker = p.id if state == "blocking" else None
    world.physics.set_visitors(world.visitors.bodies())


def test_a_visitor_in_the_robots_way_is_seen_by_the_laser_and_the_sonar(museum):
    w = visitor_world(museum, "[16.0, 8.5, 0]")  # in the hall, facing east: 12 m free ahead
    place(w, 30.0, 14.0)  # far away
    assert w.laser_scan(noise=False)[180] > 3.0
    place(w, 17.5, 8.5)  # 1.5 m ahead
    ahead = float(w.laser_scan(noise=False)[180])
    assert ahead == pytest.approx(1.5 - RADIUS, abs=0.03)
    assert float(np.median([w.sonar_scan()[0] for _ in range(7)])) == pytest.approx(1.5 - RADIUS, abs=0.1)
    truth = w.truth()["visitors"]
    assert truth[0]["pose"] == [17.5, 8.5] and truth[0]["state"] == "viewing"


def test_a_visitor_in_its_way_steps_aside_and_one_who_blocks_it_on_purpose_is_bumped_into(museum):
    w = visitor_world(museum, "[16.0, 8.5, 0]")
    place(w, 17.6, 8.5)
    w.set_base_command(0.4, 0.0)
    for _ in range(300):
        w.step(0.02)
        w.set_base_command(0.4, 0.0)
    assert not w.collisions and w.truth_pose()[0] > 17.6  # it made way, the robot drove past
    (p,) = w.visitors.people
    assert abs(p.y - 8.5) >= 0.9 and p.state == "viewing"
    w = visitor_world(museum, "[16.0, 8.5, 0]")
    place(w, 17.2, 8.5, "blocking")
    w.set_base_command(0.4, 0.0)
    for _ in range(200):
        w.step(0.02)
        w.set_base_command(0.4, 0.0)
    x, _y, _th = w.truth_pose()
    assert x < 17.2 - RADIUS - b21.RADIUS + 0.02  # it did not pass through
    assert [c["kind"] for c in w.collisions][:1] == ["person"]
