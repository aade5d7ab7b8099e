"""The stabilizers of the top-level plan wait while somebody hands an item over.

A person asked to put a letter into the container answers a few seconds later. Relocalizing in
between would drive the robot off and evaporate the wait for the button press: the press is
lost while the letter is already on board (seen on the whole system as `nobody-loaded-a-letter`
with the item in the robot).
"""

from __future__ import annotations

from src_agent.plans.top_level import LOST_CONFIRM, stabilizers
from src_agent.rpl import Interpreter, fl_apply, prim, seq, wait_time, with_policy, with_valve
from src_agent.rpl.process_modules import Activation, ProcessModule


class ActiveLocalize(ProcessModule):
    """ACTIVE-LOCALIZE that takes 4 s and leaves the robot localized."""

    def __init__(self) -> None:
        super().__init__("ACTIVE-LOCALIZE")

    def activate(self, activation: Activation) -> None:
        def done() -> None:
            self.interpreter.fluents["LOST?"].set(False)
            activation.succeed(True)

        activation.handle = self.interpreter.call_later(4.0, done)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()


def courier_interpreter() -> Interpreter:
    ip = Interpreter()
    ip.log = []
    ip.register_primitive("EVENT", lambda ctx, kind, **data: ip.log.append((ip.now, kind)))
    ip.register_primitive("LOG", lambda ctx, what: ip.log.append((ip.now, what)))
    ip.register_primitive("ADAPTOR-FAILED", lambda ctx, adaptor, failure: ip.log.append((ip.now, "failed")))
    ip.register_process_module(ActiveLocalize())
    for name, value in (("LOST?", False), ("BATTERY-LOW?", False), ("BATTERY-FULL?", True)):
        ip.fluent(name, value)
    free = fl_apply(
        lambda h: h is None, ip.valves["BUTTONS"].holder, name="BUTTONS-FREE?", none_passthrough=False
    )
    ip.fluents.add(free)
    ip.keep = free
    return ip


def test_relocalization_waits_until_the_letter_is_handed_over():
    ip = courier_interpreter()
    ip.call_at(1.0, ip.fluents["LOST?"].set, True)  # lost one second after asking
    loading = with_valve(
        "WHEELS",
        with_valve("BUTTONS", seq(prim("LOG", "asked"), wait_time(5.0), prim("LOG", "pressed"))),
        priority=10,
    )
    ip.run_until_complete(with_policy(stabilizers(), seq(loading, wait_time(10.0))))
    assert ip.log == [(0.0, "asked"), (5.0, "pressed"), (6.0, "relocalize-start"), (10.0, "relocalize-end")]


def test_relocalization_interrupts_driving_once_the_robot_stays_lost():
    ip = courier_interpreter()
    ip.call_at(1.0, ip.fluents["LOST?"].set, True)
    driving = with_valve(
        "WHEELS", seq(prim("LOG", "driving"), wait_time(5.0), prim("LOG", "arrived")), priority=10
    )
    ip.run_until_complete(with_policy(stabilizers(), seq(driving, wait_time(10.0))))
    assert ip.log[:3] == [
        (0.0, "driving"),
        (1.0 + LOST_CONFIRM, "relocalize-start"),
        (5.0 + LOST_CONFIRM, "relocalize-end"),
    ]


def test_single_lost_estimates_do_not_relocalize():
    """A second maximum for one or two scans (a person beside the robot) is not being lost."""
    ip = courier_interpreter()
    lost = ip.fluents["LOST?"]
    for t in (1.0, 2.0, 3.0):  # three flickers, each shorter than LOST_CONFIRM, with good estimates between
        ip.call_at(t, lost.set, True)
        ip.call_at(t + 0.6 * LOST_CONFIRM, lost.set, False)
    driving = with_valve(
        "WHEELS", seq(prim("LOG", "driving"), wait_time(5.0), prim("LOG", "arrived")), priority=10
    )
    ip.run_until_complete(with_policy(stabilizers(), seq(driving, wait_time(1.0))))
    assert ip.log == [(0.0, "driving"), (5.0, "arrived")]
