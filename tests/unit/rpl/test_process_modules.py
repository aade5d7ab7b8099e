"""The process-module protocol (Fig. 2.12), the registry and the simulated module."""

import threading

import pytest

from src_agent.rpl import (
    ACTIVE,
    DEACTIVATED,
    FAILED,
    SUCCEEDED,
    Activation,
    Interpreter,
    ProcessModule,
    ProcessModuleRegistry,
    RealtimeClock,
    SimulatedProcessModule,
    TaskStatus,
    achieve,
    par,
    pm_call,
    ref,
    seq,
    try_par,
    value_of,
    wait_for,
    wait_time,
    with_local_fluents,
)


def test_pm_call_waits_for_success_and_returns_the_result():
    ip = Interpreter()
    pm = SimulatedProcessModule("GRAB-IMAGE", 0.25, effect=lambda a: ("IMG", a.params["camera"]))
    ip.register_process_module(pm)
    task = ip.run_until_complete(pm_call("GRAB-IMAGE", camera=":LEFT", size=(240, 320)))
    assert task.status is TaskStatus.SUCCEEDED and task.result == ("IMG", ":LEFT") and ip.now == 0.25
    assert pm.status.value == SUCCEEDED
    assert pm.events("activate") == [(0.0, {"camera": ":LEFT", "size": (240, 320)})]


def test_grab_image_fragment_with_local_fluents_and_done_pulse():
    """Fig. 2.13: local fluents passed to the module, wait for DONE-FL, read IMG-ID-FL."""
    ip = Interpreter()

    def grab(act):
        act.params["grabbed-image"].set(17)

    ip.register_process_module(SimulatedProcessModule("GRAB-IMAGE", 0.5, effect=grab))
    plan = with_local_fluents(
        ["IMG-ID-FL", ("DONE-FL", False)],
        seq(
            pm_call(
                "GRAB-IMAGE",
                camera=":LEFT",
                size=(240, 320),
                color=True,
                **{"grabbed-image": ref("IMG-ID-FL"), "done": ref("DONE-FL")},
            ),
            wait_for(ref("DONE-FL")),
            wait_for(value_of(ref("IMG-ID-FL"))),
        ),
    )
    task = ip.run_until_complete(plan)
    assert task.status is TaskStatus.SUCCEEDED and task.result == 17


def test_failure_signal_becomes_a_plan_failure():
    ip = Interpreter()
    ip.register_process_module(SimulatedProcessModule("ROBOT-GOTO", 2.0, failure=":path-blocked"))
    task = ip.run_until_complete(pm_call("ROBOT-GOTO", x=1, y=2))
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":path-blocked"
    assert task.failure.data == {"module": "ROBOT-GOTO"} and ip.now == 2.0


def test_evaporation_deactivates_the_module():
    ip = Interpreter()
    slow = SimulatedProcessModule("DETECT-DOOR-WITH-LASER", 10.0)
    fast = SimulatedProcessModule("DETECT-DOOR-WITH-CAMERA", 1.0, effect=lambda a: "open")
    ip.register_process_module(slow)
    ip.register_process_module(fast)
    task = ip.run_until_complete(
        try_par(pm_call("DETECT-DOOR-WITH-LASER"), pm_call("DETECT-DOOR-WITH-CAMERA"))
    )
    assert task.result == "open"
    assert [k for _, k, _ in slow.log] == ["activate", "deactivate"]
    assert slow.status.value == DEACTIVATED and not slow.active
    ip.run_until(20)
    assert [k for _, k, _ in slow.log] == ["activate", "deactivate"]  # it never reported later


def test_registry_replacement_swaps_the_implementation_without_touching_the_plan():
    plan = pm_call("PROCESS-IMAGE", operator=":CANNY")
    outcomes = []
    for impl in (
        SimulatedProcessModule("PROCESS-IMAGE", 1.0, effect=lambda a: "edges"),
        SimulatedProcessModule("PROCESS-IMAGE", 3.0, failure=":no-edges"),
    ):
        registry = ProcessModuleRegistry([impl])
        ip = Interpreter(process_modules=registry)
        task = ip.run_until_complete(plan)
        outcomes.append((task.status, task.result, ip.now))
    assert outcomes == [(TaskStatus.SUCCEEDED, "edges", 1.0), (TaskStatus.FAILED, None, 3.0)]


def test_unknown_module_fails():
    ip = Interpreter()
    with pytest.raises(ValueError, match="NOPE"):  # refused at spawn (test_spawn_checks.py)
        ip.spawn(pm_call("NOPE"))
    # a plan made at run time (a goal reduction) is not checked: it fails when it reaches the call
    ip.library.register("achieve", ("MOVED", "?x"), lambda x: pm_call("NOPE"))
    task = ip.run_until_complete(achieve(("MOVED", 1)))
    assert task.failure.keyword == ":unknown-process-module"


class Goto(ProcessModule):
    """A hand-written module: feedback fluent, exclusive, completes from another thread."""

    exclusive = True

    def setup(self, interpreter):
        super().setup(interpreter)
        self.feedback_fluent("NR-OF-REMAINING-DESTS", 0)
        self.started = []

    def activate(self, activation: Activation):
        self.started.append(activation)
        activation.feedback("NR-OF-REMAINING-DESTS", len(activation.params["via"]) + 1)


def test_exclusive_module_supersedes_the_running_activation_and_feedback_fluents_are_global():
    ip = Interpreter()
    goto = Goto("ROBOT-GOTO")
    ip.register_process_module(goto)
    task = ip.spawn(
        par(pm_call("ROBOT-GOTO", via=((1, 1),)), seq(wait_time(1), pm_call("ROBOT-GOTO", via=())))
    )
    ip.run_until(2)
    assert ip.fluents["NR-OF-REMAINING-DESTS"].value == 1
    first, second = goto.started
    assert first.status.value == FAILED and first.failure.keyword == ":superseded"
    assert task.status is TaskStatus.FAILED and task.failure.keyword == ":superseded"
    assert second.status.value == DEACTIVATED  # evaporated with the failed par


def test_activation_reports_from_another_thread_are_posted():
    ip = Interpreter(clock=RealtimeClock(rate_hint=1.0))
    goto = Goto("ROBOT-GOTO")
    ip.register_process_module(goto)
    task = ip.spawn(pm_call("ROBOT-GOTO", via=((0, 0), (1, 1))))

    def worker():
        while not goto.started:
            threading.Event().wait(0.001)
        act = goto.started[0]
        act.feedback("NR-OF-REMAINING-DESTS", 0)
        act.succeed("arrived")

    ip.step()  # start the plan: activates the module
    thread = threading.Thread(target=worker)
    thread.start()
    ip.run_until_complete(task, timeout=5.0)
    thread.join()
    assert task.status is TaskStatus.SUCCEEDED and task.result == "arrived"
    assert ip.fluents["NR-OF-REMAINING-DESTS"].value == 0
    assert goto.status.value == SUCCEEDED


def test_module_must_be_registered_with_an_interpreter():
    pm = SimulatedProcessModule("X")
    with pytest.raises(RuntimeError):
        pm.start({})
    assert pm.status.value == "idle" and ACTIVE == "active"


def test_activation_errors_become_failures():
    class Broken(ProcessModule):
        def activate(self, activation):
            raise OSError("bus down")

    ip = Interpreter()
    ip.register_process_module(Broken("BROKEN"))
    task = ip.run_until_complete(pm_call("BROKEN"))
    assert task.failure.keyword == ":activation-error" and "bus down" in task.failure.data["error"]


def test_random_durations_are_reproducible_for_a_seed():
    def run(seed):
        ip = Interpreter(seed=seed)
        ip.register_process_module(SimulatedProcessModule("OP", lambda params, rng: rng.uniform(1, 5)))
        ip.run_until_complete(seq(pm_call("OP"), pm_call("OP"), pm_call("OP")))
        return ip.now

    assert run(3) == run(3) != run(4)
