"""Restartable plans (book 3.3.2) and a revision rule applied to a running plan (3.4.2)."""

from hypothesis import given, settings
from hypothesis import strategies as st

from src_agent.rpl import (
    Interpreter,
    Match,
    P,
    RevisionRule,
    StateStore,
    TaskStatus,
    at_location_subplans,
    fcall,
    find,
    find_named,
    format_plan,
    get_at,
    named,
    par,
    plan,
    prim,
    ref,
    revise_running,
    seq,
    wait_for,
    whenever,
    with_policy,
    with_valve,
    without_step,
)

from .rpl_book_plans import CourierWorld, delivery

# ---------------------------------------------------------------- restartability property


@st.composite
def tours(draw):
    n = draw(st.integers(1, 4))
    # a random execution order of all pickups and putdowns in which each pickup precedes its putdown
    remaining = {i: ["PICKUP", "PUTDOWN"] for i in range(n)}
    sequence = []
    while remaining:
        i = draw(st.sampled_from(sorted(remaining)))
        sequence.append(f"{remaining[i].pop(0)}-D{i}")
        if not remaining[i]:
            del remaining[i]
    pairs = [
        (a, b)
        for k, a in enumerate(sequence)
        for b in sequence[k + 1 :]
        if a.split("-")[1] != b.split("-")[1]
    ]
    order = draw(st.lists(st.sampled_from(pairs), unique=True, max_size=6)) if pairs else []
    activations = draw(st.lists(st.floats(0.0, 40.0), max_size=6))
    return n, order, activations


@settings(max_examples=80, deadline=None)
@given(tours())
def test_tour_plan_is_restartable(tour):
    n, order, activations = tour
    ip = Interpreter(state=StateStore())
    world = CourierWorld(ip, goto=3.0, handling=2.0)
    steps = [delivery(f"D{i}", f"obj{i}", f"A-1{i}1", f"A-1{i}2") for i in range(n)]
    tour_plan = plan(*steps, order=order)
    for run_time in activations:  # activate, run a while, deactivate
        task = ip.spawn(tour_plan)
        ip.run_for(run_time)
        ip.evaporate(task)
        ip.run_for(0.0)
        assert ip.valves["WHEELS"].holder.value is None
        assert not world.pick_up.active and not world.put_down.active and not world.goto.active
    task = ip.run_until_complete(tour_plan)  # the last activation runs to the end
    assert task.status is TaskStatus.SUCCEEDED
    picks, puts = world.completed(world.pick_up), world.completed(world.put_down)
    # (1) every pickup and putdown executed, (3) each at most once
    assert sorted(obj for _, _, obj in picks) == [f"obj{i}" for i in range(n)]
    assert sorted(obj for _, _, obj in puts) == [f"obj{i}" for i in range(n)]
    # (2) the execution order satisfies the ordering constraints
    done = {f"PICKUP-D{obj[3:]}": (start, end) for start, end, obj in picks}
    done.update({f"PUTDOWN-D{obj[3:]}": (start, end) for start, end, obj in puts})
    for i in range(n):
        assert done[f"PICKUP-D{i}"][1] <= done[f"PUTDOWN-D{i}"][0]
    for first, second in order:
        assert done[first][1] <= done[second][0], (first, second)
    assert all(ip.state.get(f"D{i}") == "delivered" for i in range(n))


def test_deactivation_mid_operation_repeats_only_the_unfinished_operation():
    ip = Interpreter()
    world = CourierWorld(ip, goto=3.0, handling=2.0)
    tour = plan(delivery("D0", "obj0", "A-101", "A-102"))
    task = ip.spawn(tour)
    ip.run_for(4.0)  # goto done at 3, pick-up under way
    ip.evaporate(task)
    assert [k for _, k, _ in world.pick_up.log] == ["activate", "deactivate"]
    ip.run_for(1.0)
    ip.run_until_complete(tour)
    assert len(world.completed(world.pick_up)) == 1 and len(world.completed(world.put_down)) == 1
    task = ip.run_until_complete(tour)  # a further activation has nothing left to do
    assert task.status is TaskStatus.SUCCEEDED and task.started_at == task.ended_at
    assert len(world.completed(world.put_down)) == 1


# ---------------------------------------------------------------- CLOSED-DOOR-TACTICS on a running plan


def closed_door_tactics(ip):
    """If a delivery cannot be completed because of a closed door, move it from the active
    primaries into the opportunistic primaries, triggered by the door becoming open."""

    def applicable(plan_node):
        room = ip.fluents["CLOSED-DOOR"].value
        if room is None:
            return None
        [active] = find(plan_node, P("named", "ACTIVE-PRIMARIES"))
        steps = active.node.children[0]
        for index, step in enumerate(steps.children):
            if any(m.bindings["?loc"] == room for m in at_location_subplans(step)):
                return Match(active.path, active.node, {"?tlc": step, "?index": index, "?room": room})
        return None

    def transform(plan_node, match):
        steps = match.node.children[0]
        tlc, room = match.bindings["?tlc"], match.bindings["?room"]
        opp_path = find_named(plan_node, "OPPORTUNISTIC-PRIMARIES")
        opportunities = get_at(plan_node, opp_path)
        opportunity = named(
            f"OPPORTUNITY-{tlc.name}",
            seq(wait_for(fcall("DOOR-OPEN?", room)), with_valve("WHEELS", tlc, priority=10)),
        )
        new_opp = opportunities.with_child(
            0, opportunities.children[0].replace(children=(opportunity, *opportunities.children[0].children))
        )
        return [
            (match.path, match.node.with_child(0, without_step(steps, match.bindings["?index"]))),
            (opp_path, new_opp),
        ]

    return RevisionRule("CLOSED-DOOR-TACTICS", applicable, transform)


def test_closed_door_tactics_revises_the_running_plan_without_restarting_completed_steps():
    ip = Interpreter()
    world = CourierWorld(ip, goto=5.0, handling=2.0, closed=("A-120",))
    rule = closed_door_tactics(ip)
    revisions = []

    def tactics(ctx):
        revisions.append(ip.now)
        assert revise_running(ip, ctx.top, rule)
        ip.fluents["CLOSED-DOOR"].set(None)

    ip.register_primitive("CLOSED-DOOR-TACTICS", tactics)
    src = with_policy(
        whenever(ref("CLOSED-DOOR-DETECTED?"), prim("CLOSED-DOOR-TACTICS")),
        par(
            named(
                "ACTIVE-PRIMARIES",
                plan(
                    delivery("D1", "letter", "A-111", "A-120"),
                    delivery("D2", "book", "A-113", "A-114"),
                    order=[("PICKUP-D2", "PUTDOWN-D1"), ("PUTDOWN-D1", "PUTDOWN-D2")],
                ),
            ),
            named("OPPORTUNISTIC-PRIMARIES", par()),
        ),
    )
    world.open_door("A-120", 22.0)
    top = ip.run_until_complete(src)
    assert top.status is TaskStatus.SUCCEEDED

    # D1's put-down at A-120 failed at t=19 (door closed) and the tactics fired at once
    assert revisions == [19.0]
    picks = world.completed(world.pick_up)
    puts = world.completed(world.put_down)
    # completed steps were not restarted: each pick-up ran exactly once, before the revision
    assert [(obj, end) for _, end, obj in picks] == [("letter", 7.0), ("book", 14.0)]
    assert len(world.pick_up.events("activate")) == 2
    # the opportunity (door open at 22) interrupted D2's put-down trip, delivered the letter,
    # and D2 then resumed and completed
    assert [obj for _, _, obj in puts] == ["letter", "book"]
    letter_end = puts[0][1]
    assert puts[0][0] >= 22.0 and puts[1][0] > letter_end
    superseded = [t for t, p in world.goto.events("activate") if p["room"] == "A-114"]
    assert len(superseded) == 2 and superseded[0] < 22.0 < superseded[1]
    assert ip.state.get("D1") == "delivered" and ip.state.get("D2") == "delivered"

    # the plan now shows the revision: D1 is an opportunity waiting for the door
    text = format_plan(top.node)
    active_text = format_plan(get_at(top.node, find_named(top.node, "ACTIVE-PRIMARIES")))
    opp_text = format_plan(get_at(top.node, find_named(top.node, "OPPORTUNISTIC-PRIMARIES")))
    assert "PICKUP-D1" not in active_text and "PICKUP-D2" in active_text
    assert ":order" not in active_text
    assert "(named-subplan OPPORTUNITY-D1" in opp_text and "(wait-for (DOOR-OPEN? A-120))" in opp_text
    assert "(with-valve WHEELS" in opp_text and ":priority 10" in opp_text
    assert "CLOSED-DOOR-TACTICS" in text


def test_at_location_failure_is_not_swallowed_and_releases_wheels():
    from src_agent.rpl import at_location, fail

    ip = Interpreter()
    CourierWorld(ip, goto=1.0)
    task = ip.run_until_complete(at_location("A-101", seq(prim_ok(ip), fail(":letter-too-big"))))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":letter-too-big"
    assert ip.now == 1.0 and ip.valves["WHEELS"].holder.value is None


def prim_ok(ip):
    ip.register_primitive("OK", lambda ctx: True)
    return prim("OK")


def test_at_location_reduction_is_visible_in_the_task_tree():
    from src_agent.rpl import at_location, format_task_tree

    ip = Interpreter()
    CourierWorld(ip, goto=1.0)
    task = ip.run_until_complete(at_location("A-101", prim_ok(ip), name="VISIT"))
    at_task = task.children[0]
    assert "(with-valve WHEELS" in format_plan(at_task.ext)
    tree = format_task_tree(task)
    assert "(achieve (LOC ROBOT A-101))" in tree and "(pm-call GOTO :room A-101)" in tree
