"""The book's RPL listings run on the interpreter and behave as the book describes."""

import math

import pytest

from src_agent.rpl import (
    EventTrace,
    Interpreter,
    P,
    SimulatedProcessModule,
    TaskStatus,
    achieve,
    fcall,
    find,
    fl_distance,
    format_plan,
    ip_pipeline,
    ip_step,
    par,
    pm_call,
    prim,
    ref,
    seq,
    wait_for,
    wait_time,
    with_local_fluents,
    with_valve,
)

from .rpl_book_plans import (
    LetterWorld,
    MotionWorld,
    TurnWorld,
    angle_diff,
    load_letter,
    try_load_letter,
    turn_backwards,
)

# ---------------------------------------------------------------- TURN-BACKWARDS


def test_turn_backwards_turns_half_way_round():
    ip = Interpreter()
    world = TurnWorld(ip, orientation=10.0, rate=30.0)
    task = ip.run_until_complete(turn_backwards())
    assert task.status is TaskStatus.SUCCEEDED
    assert angle_diff(world.robot_o.value, 190.0) < 5.0
    assert world.turn_starts == [0.0]  # one iteration was enough
    assert 5.5 <= ip.now <= 6.1  # 180 deg at 30 deg/s, minus the 5 deg tolerance
    assert world.stopped.value is True  # ROBOT-STOP ran
    assert ip.valves["WHEELS"].holder.value is None


def test_turn_backwards_retries_after_a_stop_and_completes():
    ip = Interpreter()
    world = TurnWorld(ip, orientation=0.0, rate=30.0)
    world.bump(2.0)  # something stops the robot after 60 degrees
    task = ip.run_until_complete(turn_backwards())
    assert task.status is TaskStatus.SUCCEEDED
    assert world.turn_starts == [0.0, 2.0]  # the n-times loop started a second turn at once
    assert angle_diff(world.robot_o.value, 180.0) < 5.0


def test_turn_backwards_fails_after_three_timeouts_when_the_wheels_are_stuck():
    ip = Interpreter()
    world = TurnWorld(ip, orientation=0.0, rate=0.0)
    task = ip.run_until_complete(turn_backwards())
    assert task.status is TaskStatus.FAILED
    assert task.failure.keyword == ":uncompleted-turn"
    assert task.failure.data == {"angle": 0.0}
    assert world.turn_starts == [0.0, 10.0, 20.0]
    assert ip.now == pytest.approx(30.0)
    assert ip.valves["WHEELS"].holder.value is None  # the valve is released on failure too


def test_turn_backwards_prints_like_the_listing():
    text = format_plan(turn_backwards())
    for fragment in (
        "(with-valve WHEELS",
        "(with-local-fluents",
        "(n-times 3",
        "(ROBOT-START-TURN-RIGHT)",
        "(try-in-parallel",
        "(wait-for turned-far-enough?)",
        "(wait-for robot-stopped?)",
        "(wait-time 10)",
        "(ROBOT-STOP)",
        ":until turned-far-enough?",
        '(fail ":uncompleted-turn"',
        "(FACING-DIR? (fluent-value (REMAINDER (+ ROBOT-O 180) 360)) 5)",
    ):
        assert fragment in text, fragment
    assert text.index("(n-times 3") < text.index("(try-in-parallel") < text.index("(ROBOT-STOP)")


# --------------------------------------------------------------- IN-HALLWAY? (Fig. 2.11) and the doorway plan


def test_in_hallway_network_follows_robot_y():
    ip = Interpreter()
    robot_y = ip.fluent("ROBOT-Y", 2.0)
    in_hallway = (robot_y > 7.8) & (robot_y < 13.3)
    assert str(in_hallway) == "(and (> ROBOT-Y 7.8) (< ROBOT-Y 13.3))"
    seen = []
    in_hallway.add_waiter(lambda f: seen.append((robot_y.value, f.value)))
    for y in (5.0, 8.0, 10.0, 13.3, 20.0, 9.0):
        robot_y.set(y)
    assert in_hallway.value is True
    assert seen == [(8.0, True), (13.3, False), (9.0, True)]  # notified only on changes


def test_concurrent_reactive_doorway_plan_switches_travel_modes():
    """Fig. 3.9's plan: follow the path while a second process adapts the travel mode."""
    ip = Interpreter()
    world = MotionWorld(ip, 0.0, 0.0)
    modes = []
    ip.register_primitive("SET-NAVIGATION-STRATEGY", lambda ctx, mode: modes.append((ip.now, mode)))
    ip.register_function("DISTANCE-TO", lambda x, y, px, py: math.hypot(x - px, y - py))
    plan = par(
        pm_call("ROBOT-GOTO", x=10.0, y=0.0),
        with_local_fluents(
            [
                ("distance-to-doorway", fcall("DISTANCE-TO", ref("ROBOT-X"), ref("ROBOT-Y"), 5.0, 0.0)),
                ("entering-dw?", ref("distance-to-doorway") < 1.0),
                ("entering-hw?", ref("distance-to-doorway") > 1.0),
            ],
            seq(
                prim("SET-NAVIGATION-STRATEGY", "office"),
                wait_for(ref("entering-dw?")),
                prim("SET-NAVIGATION-STRATEGY", "doorway"),
                wait_for(ref("entering-hw?")),
                prim("SET-NAVIGATION-STRATEGY", "hallway"),
            ),
        ),
    )
    task = ip.run_until_complete(plan)
    assert task.status is TaskStatus.SUCCEEDED
    assert [m for _, m in modes] == ["office", "doorway", "hallway"]
    assert modes[1][0] == pytest.approx(4.5) and modes[2][0] == pytest.approx(6.5)
    assert (world.x.value, world.y.value) == (10.0, 0.0)


def test_fluent_distance_network():
    ip = Interpreter()
    x, y = ip.fluent("ROBOT-X", 0.0), ip.fluent("ROBOT-Y", 0.0)
    d = fl_distance((x, y), (3.0, 4.0))
    assert d.value == 5.0 and str(d) == "(distance (ROBOT-X ROBOT-Y) (3.0 4.0))"
    x.set(3.0)
    assert d.value == 4.0


# ---------------------------------------------------------------- IP pipeline (3.2.2, Fig. 3.12)


def ip_example():
    return ip_pipeline(
        "IP-EXAMPLE",
        inputs={"IMAGE": "img-in"},
        outputs={"IMAGE": "img-out"},
        steps=[
            ip_step("CREATE-ROI", "RPL-CREATE-ROI", outputs=("ROI",), borders=((100, 10), (240, 240))),
            ip_step(
                "PROCESS-IMAGE",
                "RPL-PROCESS-IMAGE",
                outputs=("IMAGE", "ROI"),
                operator=":CANNY",
                threshold=80,
            ),
        ],
        connections=[
            ((":INPUT", "IMAGE"), ("PROCESS-IMAGE", "IMAGE")),
            ((":INPUT", "IMAGE"), ("CREATE-ROI", "IMAGE")),
            (("CREATE-ROI", "ROI"), ("PROCESS-IMAGE", "ROI")),
            (("PROCESS-IMAGE", "IMAGE"), (":OUTPUT", "IMAGE")),
        ],
    )


def _image_operators(ip):
    def create_roi(act):
        act.params["roi-out"].set(("ROI", act.params["image"], act.params["borders"]))

    def process_image(act):
        p = act.params
        p["image-out"].set((p["operator"], p["image"], p["roi"], p["threshold"]))
        p["roi-out"].set(p["roi"])

    create = SimulatedProcessModule("RPL-CREATE-ROI", 0.5, effect=create_roi)
    process = SimulatedProcessModule("RPL-PROCESS-IMAGE", 1.0, effect=process_image)
    ip.register_process_module(create)
    ip.register_process_module(process)
    return create, process


def test_ip_pipeline_expands_into_local_fluents_and_order_constraints():
    plan = ip_example()
    text = format_plan(plan)
    assert "(named-subplan IP-EXAMPLE" in text
    assert "(with-local-fluents" in text
    for decl in (
        "(create-roi-done-fl false)",
        "(create-roi-roi-fl false)",
        "(process-image-done-fl false)",
        "(process-image-image-fl false)",
        "(process-image-roi-fl false)",
    ):
        assert decl in text
    assert "(drive img-out process-image-image-fl" in text
    assert "(:order CREATE-ROI PROCESS-IMAGE)" in text
    assert ":roi (fluent-value create-roi-roi-fl)" in text
    assert "(wait-for create-roi-done-fl)" in text
    [plan_match] = find(plan, P("plan"))
    assert plan_match.node.get("order") == (("CREATE-ROI", "PROCESS-IMAGE"),)
    assert [c.name for c in plan_match.node.children] == ["CREATE-ROI", "PROCESS-IMAGE"]


def test_ip_pipeline_runs_its_steps_in_data_flow_order():
    ip = Interpreter()
    ip.fluent("img-in", "IMG-7")
    img_out = ip.fluent("img-out", None)
    create, process = _image_operators(ip)
    task = ip.run_until_complete(ip_example())
    assert task.status is TaskStatus.SUCCEEDED
    roi = ("ROI", "IMG-7", ((100, 10), (240, 240)))
    assert img_out.value == (":CANNY", "IMG-7", roi, 80)
    assert create.events("activate")[0][0] == 0.0
    assert process.events("activate")[0][0] == 0.5  # only after CREATE-ROI signalled done
    assert ip.now == 1.5


# ---------------------------------------------------------------- TRY-LOAD-LETTER / LOAD-LETTER (3.2.4)


def test_try_load_letter_succeeds_when_the_button_is_pressed_in_the_first_round():
    ip = Interpreter()
    world = LetterWorld(ip)
    world.press(5.0, "red")
    task = ip.run_until_complete(try_load_letter("LETTER-1"))
    assert task.status is TaskStatus.SUCCEEDED
    assert ip.now == 5.0
    assert len(world.speech.events("activate")) == 1


def test_try_load_letter_asks_twice():
    ip = Interpreter()
    world = LetterWorld(ip)
    world.press(20.0, "red")
    task = ip.run_until_complete(try_load_letter("LETTER-1"))
    assert task.status is TaskStatus.SUCCEEDED
    assert [t for t, _ in world.speech.events("activate")] == [0.0, 16.0]
    assert ip.now == 20.0


def test_try_load_letter_fails_when_nobody_loads_a_letter():
    ip = Interpreter()
    world = LetterWorld(ip)
    task = ip.run_until_complete(try_load_letter("LETTER-1"))
    assert task.status is TaskStatus.FAILED
    assert task.failure.keyword == ":nobody-loaded-a-letter"
    assert ip.now == 32.0  # 2 x (1 s speech + 15 s wait)
    assert len(world.speech.events("activate")) == 2


def test_load_letter_updates_designator_and_container_and_holds_its_valves():
    ip = Interpreter()
    world = LetterWorld(ip)
    world.press(3.0, "green")
    trace = EventTrace(kinds={"with-valve"})
    ip.add_tracer(trace)
    notes = []
    ip.register_primitive("NOTE", lambda ctx, what: notes.append((ip.now, what)))  # before spawning
    task = ip.spawn(load_letter("LETTER-1"))
    other = ip.spawn(with_valve("WHEELS", prim("NOTE", "moved")))  # a concurrent plan wanting WHEELS
    ip.run_until_complete(task)
    assert task.status is TaskStatus.SUCCEEDED
    assert world.desigs["LETTER-1"] == {"color": "green", "loc": "CONTAINER"}
    assert world.container == ["LETTER-1"]
    ip.run_until_complete(other)
    assert notes == [(3.0, "moved")]  # it had to wait until LOAD-LETTER released WHEELS
    other_valve = other.children[0]
    starts = [e.time for e in trace.of("start") if e.task is other_valve]
    ends = [e.time for e in trace.of("end") if e.task is other_valve]
    assert starts == [0.0] and ends == [3.0]
    assert ip.valves["BUTTONS"].holder.value is None


def test_load_letter_fails_when_carrying_two_identical_letters():
    ip = Interpreter()
    world = LetterWorld(ip)
    world.desigs["LETTER-0"] = {"color": "red", "loc": "CONTAINER"}
    world.press(2.0, "red")
    task = ip.run_until_complete(load_letter("LETTER-1"))
    assert task.status is TaskStatus.FAILED
    assert task.failure.description == "carrying two identical letters"
    assert ip.valves["WHEELS"].holder.value is None and ip.valves["BUTTONS"].holder.value is None


def test_load_letter_failure_propagates_nobody_loaded():
    ip = Interpreter()
    LetterWorld(ip)
    task = ip.run_until_complete(load_letter("LETTER-1"))
    assert task.failure.keyword == ":nobody-loaded-a-letter"
    assert ip.valves["WHEELS"].holder.value is None


# ---------------------------------------------------------------- interruptible ACHIEVE(LOC) (3.3.2)


def test_achieve_loc_resumes_after_a_higher_priority_plan_takes_the_wheels():
    ip = Interpreter()
    world = MotionWorld(ip, 0.0, 0.0)
    interrupted_log = []
    world.interrupted.add_waiter(lambda f: interrupted_log.append((ip.now, f.value)))
    nav = ip.spawn(achieve(("LOC", "ROBOT", (10.0, 0.0))))
    # at t=4 an urgent plan (priority 5) drives the robot elsewhere and waits there
    urgent = with_valve("WHEELS", seq(pm_call("ROBOT-GOTO", x=4.0, y=5.0), wait_time(2)), priority=5)
    urgent_task = []
    ip.call_at(4.0, lambda: urgent_task.append(ip.spawn(urgent, name="URGENT")))
    ip.run_until(6.0)
    achieve_task = nav.children[0]
    valve_task = achieve_task.children[-1].children[0]
    assert valve_task.node.kind == "with-valve" and valve_task.status is TaskStatus.SUSPENDED
    assert ip.valves["WHEELS"].holder.value is urgent_task[0].children[0]
    ip.run_until_complete(nav)
    assert nav.status is TaskStatus.SUCCEEDED
    release = urgent_task[0].ended_at
    assert interrupted_log == [(4.0, True), (release, False)]
    # the first navigation plan started at the origin; after the interruption a new plan was
    # generated from where the urgent plan had left the robot
    assert world.generated[0] == ((0.0, 0.0), (10.0, 0.0))
    assert world.generated[1] == ((4.0, 5.0), (10.0, 0.0))
    assert len(world.generated) == 2
    assert (world.x.value, world.y.value) == (10.0, 0.0)
    assert release + math.hypot(6.0, 5.0) <= ip.now <= release + math.hypot(6.0, 5.0) + 0.5
    assert world.aborts == [ip.now]  # the cleanup routine ran once, at the end
    # transparency: the running plan now contains the generated navigation plan as NAV-STEP
    text = format_plan(achieve_task.ext)
    assert "(named-subplan NAV-STEP (pm-call ROBOT-GOTO :x 10.0 :y 0.0))" in text


def test_achieve_loc_plan_prints_like_the_listing():
    from .rpl_book_plans import achieve_loc_plan

    text = format_plan(achieve_loc_plan(10, 0))
    for fragment in (
        "(with-cleanup",
        "(with-valve WHEELS",
        "(loop",
        "(try-in-parallel",
        "(wait-for NAVIGATION-INTERRUPTED?)",
        "(swap-plan",
        "(GENERATE-NAV-PLAN",
        "(named-subplan NAV-STEP (no-op))",
        ":until (IS-CLOSE? 10 0)",
        "(ABORT-NAVIGATION-PROCESS)",
        ":interrupted NAVIGATION-INTERRUPTED?",
    ):
        assert fragment in text, fragment


def test_docs_show_the_listings_as_the_printer_prints_them():
    from pathlib import Path

    docs = (Path(__file__).resolve().parents[3] / "docs" / "rpl.md").read_text()
    assert format_plan(turn_backwards()) in docs
    assert format_plan(ip_example()) in docs
