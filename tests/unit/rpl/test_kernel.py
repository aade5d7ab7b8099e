"""The kernel interface: helpers written against `Kernel` run on the `Interpreter`, read fluents
with `Fluent.peek()`, and the runtime's files depend on each other without cycles."""

from __future__ import annotations

import ast
from collections.abc import Generator
from pathlib import Path
from typing import Any

from src_agent.rpl import (
    Fluent,
    Interpreter,
    Kernel,
    Node,
    Scope,
    Task,
    TaskStatus,
    fl_apply,
    prim,
    ref,
    seq,
    wait_for,
    wait_time,
)

RPL = Path(__file__).resolve().parents[3] / "src_agent" / "rpl"


def as_kernel(ip: Interpreter) -> Kernel:
    return ip  # mypy checks this assignment: the interpreter implements the protocol


def test_the_interpreter_implements_the_protocols():
    ip = Interpreter()
    assert isinstance(ip, Kernel) and isinstance(ip, Scope)
    kernel = as_kernel(ip)
    assert kernel.now == 0.0 and kernel.fluents is ip.fluents and kernel.valves is ip.valves


# A construct written only against the kernel: (sleep-then-race seconds a b) sleeps, then races
# its two children in threads of their own and kills the loser.


def ex_sleep_then_race(k: Kernel, task: Task) -> Generator[None, None, Any]:
    deadline = k.now + k.value_of(task, task.node.args[0])
    k.add_timer(deadline, task.thread)
    while k.now < deadline:
        yield
    ended: list[Task] = []

    def on_end(child: Task) -> None:
        ended.append(child)
        k.wake(task.thread)

    children = [k.spawn_thread(child, task, i, on_end) for i, child in enumerate(task.node.children)]
    try:
        while not ended:
            yield
        return ended[0].result
    finally:
        for child in children:
            if not child.done:
                k.kill(child.thread)


def test_a_construct_typed_against_the_kernel_runs_on_the_interpreter():
    ip = Interpreter()
    log = []
    ip.register_primitive("LOG", lambda ctx, what: log.append((ctx.now, what)) or what)
    ip.register_executor("sleep-then-race", ex_sleep_then_race)
    race = Node(
        "sleep-then-race",
        (2.0,),
        (seq(wait_time(5), prim("LOG", "slow")), seq(wait_time(1), prim("LOG", "fast"))),
    )
    task = ip.run_until_complete(seq(race, prim("LOG", "after")))
    assert task.status is TaskStatus.SUCCEEDED
    assert log == [(3.0, "fast"), (3.0, "after")]
    slow = task.children[0].children[0].children[0]
    assert slow.status is TaskStatus.EVAPORATED  # killed through the kernel
    ip.run_for(10)
    assert log == [(3.0, "fast"), (3.0, "after")]


def test_peek_reads_without_registering_or_waking_anything():
    ip = Interpreter()
    x = ip.fluent("X", 3)
    big = fl_apply(lambda v: v > 2, x, name="BIG?")
    notified = []
    x.add_waiter(notified.append)
    task = ip.spawn(wait_for(ref("X") > 10))
    ip.run_until(1.0)  # the plan now waits on a network over X
    waiters, dependents, dispatches = x.n_waiters, x.n_dependents, ip.dispatches
    assert x.peek() == 3 and x.peek() == x.value
    assert big.peek() is True
    assert (x.n_waiters, x.n_dependents) == (waiters, dependents)  # nothing registered
    ip.run_until(2.0)
    assert notified == [] and ip.dispatches == dispatches and not task.done  # nobody woken
    x.set(11)
    ip.run_until(3.0)
    assert notified == [x] and task.status is TaskStatus.SUCCEEDED


def test_peek_sees_a_pulse_while_it_lasts():
    ip = Interpreter()
    bell = ip.fluent("BELL", False)
    seen = []
    ip.register_primitive("RING", lambda ctx: (ctx.fluent("BELL").pulse(), seen.append(bell.peek())))
    ip.run_until_complete(prim("RING"))
    assert seen == [True] and bell.peek() is False


def test_a_free_fluent_peeks_like_value():
    f = Fluent("F", (1, 2))
    assert f.peek() == (1, 2) and f.peek() is f.value


# ---------------------------------------------------------------- dependency structure


def _runtime_imports(path: Path) -> set[str]:
    """The rpl modules a file imports outside `if TYPE_CHECKING:` blocks."""
    tree = ast.parse(path.read_text())
    guarded = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            guarded |= {id(n) for n in ast.walk(node)}
    out = set()
    for node in ast.walk(tree):
        if id(node) in guarded or not isinstance(node, ast.ImportFrom):
            continue
        if node.level == 1:
            out |= {node.module.split(".")[0]} if node.module else {a.name for a in node.names}
        elif (node.module or "").startswith("src_agent.rpl."):
            out.add(node.module.split(".")[2])
    return out


def test_no_import_cycles_between_the_runtime_files():
    deps = {f.stem: _runtime_imports(f) for f in RPL.glob("*.py")}
    for start in deps:
        stack = [(start, [start])]
        while stack:
            module, chain = stack.pop()
            for nxt in deps.get(module, ()):
                assert nxt != start, "import cycle: " + " -> ".join([*chain, nxt])
                if nxt not in chain:
                    stack.append((nxt, [*chain, nxt]))


def test_the_kernel_module_is_a_leaf():
    assert _runtime_imports(RPL / "kernel.py") == set()
    assert "interpreter" not in set().union(
        *(_runtime_imports(f) for f in RPL.glob("*.py") if f.stem not in ("__init__", "interpreter"))
    )


def test_helpers_use_only_the_public_interface():
    """No file but interpreter.py touches the interpreter's private members, and no file but
    fluents.py reads a fluent's private value."""
    ip = Interpreter()
    private = {n for n in (*vars(Interpreter), *vars(ip)) if n.startswith("_") and not n.startswith("__")}
    holders = {"ip", "interpreter", "kernel", "_ip", "k"}
    for f in RPL.glob("*.py"):
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, ast.Attribute):
                continue
            if node.attr == "_value":
                assert f.name == "fluents.py", f"{f.name}:{node.lineno} reads _value"
            base = node.value
            name = (
                base.id
                if isinstance(base, ast.Name)
                else base.attr
                if isinstance(base, ast.Attribute)
                else ""
            )
            if f.name != "interpreter.py" and name in holders:
                assert node.attr not in private, f"{f.name}:{node.lineno} uses {name}.{node.attr}"
