"""Process modules: the uniform interface between plans and continuous control processes.

This is the protocol of the book's Fig. 2.12, and the contract the bus binding implements.

Plans call a process module **by name**: ``pm_call("ROBOT-GOTO", x=..., y=...)``. The
interpreter looks the name up in its :class:`ProcessModuleRegistry`, so an implementation can
be replaced (a bus-backed one in execution, a simulated one in tests and projection) without
touching any plan.

Lifecycle (py_trees' split, so plans and modules can be built and printed without middleware):

``setup(interpreter)``
    Once, when the module is registered with an interpreter. Create feedback fluents here
    (:meth:`ProcessModule.feedback_fluent`); they are registered as global fluents under their
    names (e.g. ``NR-OF-REMAINING-DESTS``) so plans can wait on them. A bus binding subscribes
    to its topics here.
``activate(activation)``
    Start the control process with ``activation.params`` (a dict; fluent-valued parameters are
    :class:`~.fluents.Fluent` objects the module may set or pulse, e.g. ``done``). **Must not
    block.** Report later – from any thread – with ``activation.succeed(result)``,
    ``activation.fail(":description", **data)`` and ``activation.feedback(name, value)``;
    calls from other threads are posted to the interpreter thread automatically.
``deactivate(activation)``
    Stop it: called when the calling plan evaporates (pre-emption, a try-in-parallel that was
    won by another branch, a revision). Not called after success or failure. Late reports of a
    deactivated activation are ignored.

Signals: every :class:`Activation` has a ``status`` fluent (``active`` → ``succeeded`` /
``failed`` / ``deactivated``) plus ``result`` / ``failure``; the module has a ``status`` fluent
(``idle``, ``active``, or the last outcome) and its ``feedback`` fluents. A module with
``exclusive = True`` (navigation: one goal at a time) fails a running activation with
``:superseded`` when a new one starts.

:class:`SimulatedProcessModule` completes after a duration on the interpreter's clock – the
projector and the tests use it in place of the real module.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Generator, Iterator
from typing import TYPE_CHECKING, Any

from .failures import Failure, PlanFailure
from .fluents import Fluent
from .sync import WakeWaiter

if TYPE_CHECKING:
    from .kernel import Kernel
    from .tasks import Task

IDLE, ACTIVE, SUCCEEDED, FAILED, DEACTIVATED = "idle", "active", "succeeded", "failed", "deactivated"


class Activation:
    """One activation of a process module: parameters, status fluent, outcome."""

    __slots__ = ("module", "params", "id", "status", "result", "failure", "handle", "_ip")

    def __init__(self, module: ProcessModule, params: dict[str, Any], ident: int, ip: Kernel):
        self.module = module
        self.params = params
        self.id = ident
        self.status = ip.new_fluent(f"{module.name}#{ident}-STATUS", ACTIVE)
        self.result: Any = None
        self.failure: Failure | None = None
        self.handle: Any = None  # for the implementation (a timer, a bus goal id, ...)
        self._ip = ip

    @property
    def active(self) -> bool:
        return bool(self.status.peek() == ACTIVE)

    def succeed(self, result: Any = None) -> None:
        """Report success (thread-safe)."""
        self._finish(SUCCEEDED, result, None)

    def fail(self, description: str, **data: Any) -> None:
        """Report failure, e.g. ``fail(":door-closed", room="A-120")`` (thread-safe)."""
        self._finish(FAILED, None, Failure(description, data))

    def feedback(self, name: str, value: Any) -> None:
        """Update the module's feedback fluent ``name`` (thread-safe)."""
        if not self._ip.in_interpreter_thread():
            self._ip.post(self.feedback, name, value)
            return
        self.module.feedback_fluent(name).set(value)

    def _finish(self, status: str, result: Any, failure: Failure | None) -> None:
        if not self._ip.in_interpreter_thread():
            self._ip.post(self._finish, status, result, failure)
            return
        if not self.active:
            return
        self.result = result
        self.failure = failure
        self.status.set(status)
        self.module._ended(self)

    def __repr__(self) -> str:
        return f"<Activation {self.module.name}#{self.id} {self.status.peek()}>"


class ProcessModule:
    """Base class of process modules; subclasses implement :meth:`activate` / :meth:`deactivate`."""

    exclusive = False

    def __init__(self, name: str):
        self.name = name
        self.status = Fluent(f"{name}-STATUS", IDLE)
        self.feedback: dict[str, Fluent] = {}
        self.interpreter: Kernel | None = None
        self.active: list[Activation] = []
        self._ids = 0

    # ---- lifecycle hooks for implementations ----------------------------------------------
    def setup(self, interpreter: Kernel) -> None:
        """Bind to ``interpreter``; subclasses call ``super().setup`` and create feedback fluents."""
        self.interpreter = interpreter
        for fluent in self.feedback.values():
            interpreter.fluents.add(fluent)

    def activate(self, activation: Activation) -> None:
        raise NotImplementedError

    def deactivate(self, activation: Activation) -> None:
        """Stop the control process of ``activation`` (default: nothing to stop)."""

    # ---- used by implementations ---------------------------------------------------------
    def feedback_fluent(self, name: str, value: Any = None) -> Fluent:
        """The feedback fluent ``name``, created (and registered globally) on first use."""
        fluent = self.feedback.get(name)
        if fluent is None:
            fluent = self.feedback[name] = Fluent(name, value)
            if self.interpreter is not None:
                self.interpreter.fluents.add(fluent)
        return fluent

    def _kernel(self) -> Kernel:
        """The interpreter the module is registered with (an error before :meth:`setup`)."""
        if self.interpreter is None:
            raise RuntimeError(f"process module {self.name} is not registered with an interpreter")
        return self.interpreter

    # ---- used by the interpreter ---------------------------------------------------------
    def start(self, params: dict[str, Any]) -> Activation:
        ip = self._kernel()
        if self.exclusive:
            for old in list(self.active):
                self.deactivate(old)
                old.failure = Failure(":superseded", {"module": self.name})
                old.status.set(FAILED)
                self._ended(old)
        self._ids += 1
        activation = Activation(self, params, self._ids, ip)
        self.active.append(activation)
        self.status.set(ACTIVE)
        try:
            self.activate(activation)
        except Exception:
            activation.status.set(FAILED)
            self._ended(activation)
            raise
        return activation

    def stop(self, activation: Activation) -> None:
        if not activation.active:
            return
        self.deactivate(activation)
        activation.status.set(DEACTIVATED)
        self._ended(activation)

    def _ended(self, activation: Activation) -> None:
        if activation in self.active:
            self.active.remove(activation)
        if not self.active:
            self.status.set(activation.status.peek())

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name} {self.status.peek()}>"


class ProcessModuleRegistry:
    """Process modules by name; registering a module under an existing name replaces it."""

    def __init__(self, modules: tuple[ProcessModule, ...] | list[ProcessModule] = ()):
        self._modules: dict[str, ProcessModule] = {}
        for module in modules:
            self.register(module)

    def register(self, module: ProcessModule) -> None:
        self._modules[module.name] = module

    def get(self, name: str) -> ProcessModule:
        module = self._modules.get(name)
        if module is None:
            raise PlanFailure(Failure(":unknown-process-module", {"name": name}))
        return module

    def __contains__(self, name: object) -> bool:
        return name in self._modules

    def __iter__(self) -> Iterator[ProcessModule]:
        return iter(list(self._modules.values()))


Duration = float | Callable[[dict[str, Any], random.Random], float]


class SimulatedProcessModule(ProcessModule):
    """A control process that takes ``duration`` sim seconds on the interpreter clock.

    ``duration`` is a number or ``f(params, rng)`` (the interpreter's seeded rng: reproducible);
    ``failure`` a description or ``f(params) -> description | None``; ``effect(activation)``
    computes the result on success and may set output fluents. A fluent passed as ``done`` is
    pulsed on success (Fig. 2.13). ``log`` records (time, event, params) for tests.
    Subclasses may override :meth:`duration_for`, :meth:`failure_for` and :meth:`effect`.
    """

    def __init__(
        self,
        name: str,
        duration: Duration = 1.0,
        *,
        failure: str | Callable[[dict[str, Any]], str | None] | None = None,
        effect: Callable[[Activation], Any] | None = None,
        exclusive: bool = False,
    ):
        super().__init__(name)
        self._duration = duration
        self._failure = failure
        self._effect = effect
        self.exclusive = exclusive
        self.log: list[tuple[float, str, dict[str, Any]]] = []

    def duration_for(self, activation: Activation) -> float:
        d = self._duration
        return d(activation.params, self._kernel().rng) if callable(d) else float(d)

    def failure_for(self, activation: Activation) -> str | None:
        f = self._failure
        return f(activation.params) if callable(f) else f

    def effect(self, activation: Activation) -> Any:
        return self._effect(activation) if self._effect is not None else None

    def activate(self, activation: Activation) -> None:
        ip = self._kernel()
        self.log.append((ip.now, "activate", activation.params))
        activation.handle = ip.call_later(self.duration_for(activation), self._complete, activation)

    def deactivate(self, activation: Activation) -> None:
        activation.handle.cancel()
        self.log.append((self._kernel().now, "deactivate", activation.params))

    def _complete(self, activation: Activation) -> None:
        if not activation.active:
            return
        now = self._kernel().now
        reason = self.failure_for(activation)
        if reason:
            self.log.append((now, "fail", activation.params))
            activation.fail(reason, module=self.name)
            return
        result = self.effect(activation)
        done = activation.params.get("done")
        if isinstance(done, Fluent):
            done.pulse()
        self.log.append((now, "succeed", activation.params))
        activation.succeed(result)

    def events(self, kind: str) -> list[tuple[float, dict[str, Any]]]:
        """(time, params) of logged events of one kind (activate, succeed, fail, deactivate)."""
        return [(t, p) for t, k, p in self.log if k == kind]


def ex_pm_call(ip: Kernel, task: Task) -> Generator[None, None, Any]:
    node = task.node
    module = ip.process_modules.get(node.args[0])
    params = {k: ip.evaluate(task, v) for k, v in node.kwargs}
    try:
        activation = module.start(params)
    except PlanFailure:
        raise
    except Exception as error:
        raise PlanFailure(
            Failure(":activation-error", {"module": module.name, "error": repr(error)}, task.path)
        ) from error
    waiter = WakeWaiter(ip, task.thread)
    activation.status.add_waiter(waiter)
    try:
        while activation.active:
            yield
    finally:
        activation.status.remove_waiter(waiter)
        module.stop(activation)
    if activation.status.peek() == SUCCEEDED:
        return activation.result
    failure = activation.failure or Failure(":deactivated", {"module": module.name})
    failure.path = task.path
    raise PlanFailure(failure)
