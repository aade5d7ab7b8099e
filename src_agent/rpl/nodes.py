"""Plan nodes: a plan is a tree of plain data, never a Python closure.

Every construct of the plan language is a :class:`Node` with a ``kind`` (``"seq"``,
``"try-in-parallel"``, ``"with-valve"``, ...), positional ``args`` (conditions, names,
numbers, goals – constants, fluents or :mod:`~.expr` expressions), ``children`` (sub-plans)
and keyword parameters ``kwargs``. Nodes are immutable: revision rules build new trees that
share unchanged subtrees, and the interpreter swaps them into running tasks. Primitive actions
and process modules are referenced *by name* so a tree stays printable, matchable and
rewritable, and the same tree runs in execution and in projection.

The constructors below are the public way to build plans; their docstrings state the
semantics that the interpreter implements (``executors.py``).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Iterable, Iterator, Mapping, Sequence
from typing import Any

from .expr import _freeze

#: Slot of the plan that a goal / at-location task was reduced to (not a child of the node).
REDUCTION = -1


def _plain_repr(node: Node) -> str:
    return f"Node({node.kind!r}, {node.args!r}, {node.children!r}, {node.kwargs!r})"


#: How ``repr(node)`` prints a plan: :mod:`.printer` installs ``format_plan`` when it is imported
#: (the package imports it, so plans always print as RPL text); printing depends on nodes, not
#: the other way round.
_formatter: Callable[[Node], str] = _plain_repr


def set_formatter(formatter: Callable[[Node], str]) -> None:
    """Make ``repr(node)`` (and ``str``) print plans with ``formatter``."""
    global _formatter
    _formatter = formatter


class Node:
    """One plan construct. Compare with ``==`` (structural); nodes are not hashable.

    ``_names`` caches :func:`names_below` (nodes are immutable, so it never goes stale); it is
    not part of the plan and plays no part in comparing, printing or rewriting it.
    """

    __slots__ = ("kind", "args", "children", "kwargs", "_names")

    def __init__(
        self,
        kind: str,
        args: Sequence[Any] = (),
        children: Sequence[Node] = (),
        kwargs: Mapping[str, Any] | Iterable[tuple[str, Any]] | None = None,
    ):
        for child in children:
            if not isinstance(child, Node):
                raise TypeError(f"{kind}: child {child!r} is not a plan node")
        self.kind = kind
        self.args: tuple[Any, ...] = _freeze(tuple(args))
        self.children: tuple[Node, ...] = tuple(children)
        items = kwargs.items() if isinstance(kwargs, Mapping) else (kwargs or ())
        self.kwargs: tuple[tuple[str, Any], ...] = tuple((k, _freeze(v)) for k, v in items)
        self._names: frozenset[str] | None = None

    @classmethod
    def _make(
        cls,
        kind: str,
        args: tuple[Any, ...],
        children: tuple[Node, ...],
        kwargs: tuple[tuple[str, Any], ...],
    ) -> Node:
        """Build from parts that are already validated and frozen (tree rewriting)."""
        node = object.__new__(cls)
        node.kind, node.args, node.children, node.kwargs = kind, args, children, kwargs
        node._names = None
        return node

    # Not hashable: defining __eq__ without __hash__ sets __hash__ to None.

    def get(self, key: str, default: Any = None) -> Any:
        """Keyword parameter ``key``."""
        for k, v in self.kwargs:
            if k == key:
                return v
        return default

    @property
    def params(self) -> dict[str, Any]:
        return dict(self.kwargs)

    @property
    def name(self) -> str | None:
        """The tag of a named subplan (or a named at-location / top-level node)."""
        if self.kind in ("named", "top-level"):
            name: str = self.args[0]
            return name
        if self.kind == "at-location":
            tag: str | None = self.get("name")
            return tag
        return None

    def replace(
        self,
        *,
        args: Sequence[Any] | None = None,
        children: Sequence[Node] | None = None,
        kwargs: Mapping[str, Any] | None = None,
    ) -> Node:
        return Node(
            self.kind,
            self.args if args is None else args,
            self.children if children is None else children,
            self.kwargs if kwargs is None else kwargs,
        )

    def with_child(self, index: int, child: Node) -> Node:
        if not isinstance(child, Node):
            raise TypeError(f"{self.kind}: child {child!r} is not a plan node")
        children = list(self.children)
        children[index] = child
        return Node._make(self.kind, self.args, tuple(children), self.kwargs)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Node):
            return NotImplemented
        return (self is other) or (
            self.kind == other.kind
            and self.args == other.args
            and self.kwargs == other.kwargs
            and self.children == other.children
        )

    def __repr__(self) -> str:
        return _formatter(self)


# ---- composition -------------------------------------------------------------------------


def seq(*steps: Node) -> Node:
    """Run the steps one after the other; fail as soon as one fails. Result: the last step's."""
    return Node("seq", (), steps)


def par(*steps: Node) -> Node:
    """In parallel do: start all steps at once; succeed when all succeeded; fail as soon as one
    fails, evaporating the others."""
    return Node("par", (), steps)


def try_par(*alternatives: Node) -> Node:
    """Try in parallel: the first alternative that succeeds wins and the others evaporate; fail
    only when every alternative failed (with their failures as causes)."""
    return Node("try-in-parallel", (), alternatives)


def try_all(*alternatives: Node) -> Node:
    """TRY-ALL, the book's other name for try-in-parallel (its image-processing example); kept as
    a separate keyword so plans print the way they were written."""
    return Node("try-all", (), alternatives)


def pursue(*branches: Node) -> Node:
    """Race: end as soon as the first branch ends, with that branch's outcome; evaporate the rest."""
    return Node("pursue", (), branches)


def with_policy(policy: Node, body: Node) -> Node:
    """Run ``body`` constrained by the concurrent ``policy`` (with constraining plan P B).

    The construct ends with the body's outcome and then evaporates the policy. A policy failure
    fails the construct; a policy that succeeds just stops constraining. The policy may
    suspend the body with :func:`interrupt_primary` or pre-empt its valves.
    """
    return Node("with-policy", (), (policy, body))


def with_plan_adaptor(
    name: str,
    trigger: Any,
    body: Node,
    *,
    tactical: Iterable[str] = (),
    strategic: Iterable[str] = (),
    when: Any = None,
) -> Node:
    """A self-adapting plan (book §3.4): carry out ``body``; whenever the belief change ``trigger``
    happens (a fluent becoming true or pulsed), run the adaptor ``name``: first its ``tactical``
    adaptation methods, which decide at once and buy time, then its ``strategic`` ones, which
    may take long (they hand their work to the background) and may overwrite the tactical
    decision. Methods are registered primitives, named so that the plan prints what it does.
    ``when``: a condition the adaptor waits for before adapting (e.g. nobody handing an item
    over). A method that fails is logged and counted (``Interpreter.adaptation_failures``) and
    the others still run: an adaptor never takes the plan down, and a method that produces an
    invalid plan has it refused before anything is swapped in (``revise_running``)."""
    kw: dict[str, Any] = {"tactical": tuple(tactical), "strategic": tuple(strategic)}
    if when is not None:
        kw["when"] = when
    if not kw["tactical"] and not kw["strategic"]:
        raise ValueError(f"plan adaptor {name}: no adaptation method")
    return Node("with-plan-adaptor", (name, trigger), (body,), kw)


def interrupt_primary(body: Node) -> Node:
    """Inside a policy: suspend the primary of the enclosing with-policy, run ``body``, resume it."""
    return Node("interrupt-primary", (), (body,))


def whenever(cond: Any, body: Node) -> Node:
    """Endless loop: run ``body`` each time ``cond`` becomes true (a change to a true value or a
    pulse; true at the start counts). Triggers that come while the body runs are remembered
    and cause one more run."""
    return Node("whenever", (cond,), (body,))


def wait_for(cond: Any) -> Node:
    """Block until ``cond`` is true; result: the value that made it true."""
    return Node("wait-for", (cond,))


def wait_time(seconds: Any) -> Node:
    """Block for ``seconds`` of the interpreter's clock (sim seconds)."""
    return Node("wait-time", (seconds,))


def n_times(n: Any, body: Node, until: Any = None) -> Node:
    """Run ``body`` at most ``n`` times, stopping after an iteration that leaves ``until`` true."""
    return Node("n-times", (n,), (body,), {"until": until} if until is not None else None)


def loop(body: Node, until: Any = None) -> Node:
    """Run ``body`` again and again; with ``until``, stop after an iteration that leaves it true."""
    return Node("loop", (), (body,), {"until": until} if until is not None else None)


def if_(cond: Any, then: Node, else_: Node | None = None) -> Node:
    """Run ``then`` if ``cond`` is true when the node starts, else ``else_`` (if any)."""
    return Node("if", (cond,), (then,) if else_ is None else (then, else_))


def with_valve(valve: str, body: Node, priority: int = 0, interrupted: Any = None) -> Node:
    """Own the semaphore ``valve`` (WHEELS, CAMERA, BUTTONS) while running ``body``.

    A request with a strictly higher priority pre-empts the holder: the holder's body is
    suspended and its ``interrupted`` fluent (a name or fluent) set true; when the valve comes
    back the fluent is reset and the body resumes. Nested requests by the holder's own
    sub-plans are granted at once.
    """
    kw: dict[str, Any] = {"priority": priority}
    if interrupted is not None:
        kw["interrupted"] = interrupted
    return Node("with-valve", (valve,), (body,), kw)


def with_cleanup(body: Node, cleanup: Node) -> Node:
    """Run ``body``; run ``cleanup`` on every exit: success, failure and evaporation.

    On success or failure the construct waits for the cleanup; on evaporation the cleanup runs on
    as a detached task of its own.
    """
    return Node("with-cleanup", (), (body, cleanup))


def with_local_fluents(decls: Any, body: Node) -> Node:
    """Create local fluents for ``body``.

    ``decls`` is a name, a list of names and ``(name, init)`` pairs, or a dict name → init.
    ``init`` is evaluated in order; if it evaluates to a fluent (e.g. a network) the name is bound
    to that fluent, otherwise a new fluent with that initial value is created.
    """
    if isinstance(decls, str):
        items: list[tuple[str, Any]] = [(decls, None)]
    elif isinstance(decls, Mapping):
        items = list(decls.items())
    else:
        items = [(d, None) if isinstance(d, str) else (d[0], d[1]) for d in decls]
    return Node("with-local-fluents", (tuple(items),), (body,))


def named(name: str, body: Node) -> Node:
    """Named subplan: a tag by which plans, rules and ``:order`` constraints address ``body``."""
    return Node("named", (name,), (body,))


def plan(*steps: Node, order: Iterable[tuple[str, str]] = ()) -> Node:
    """Partial-order plan: run the steps in parallel except where ``order`` says
    ``(a, b)`` – the subplan named ``a`` must be completed before the one named ``b`` starts.
    The names may tag subplans anywhere inside the steps (e.g. at-location subplans)."""
    if len(steps) == 1 and isinstance(steps[0], (list, tuple)):
        steps = tuple(steps[0])
    order = tuple((a, b) for a, b in order)
    if order:  # the names the steps know already (`names_below`), else every name in them
        known = frozenset().union(*[names_below(s) for s in steps])
        if not all(a in known and b in known for a, b in order):
            known = frozenset(n.name for s in steps for n in _walk(s) if n.name is not None)
        for a, b in order:
            for nm in (a, b):
                if nm not in known:
                    raise ValueError(f"plan :order names unknown subplan {nm!r}")
    return Node("plan", (), steps, {"order": order})


def fail(description: str, **data: Any) -> Node:
    """Signal a failure such as ``":nobody-loaded-a-letter"``; ``data`` values are evaluated."""
    return Node("fail", (description,), (), data)


def with_failure_handler(body: Node, handler: Node, catch: str | Iterable[str] | None = None) -> Node:
    """Run ``body``; if it fails with a keyword in ``catch`` (any failure if None) run ``handler``
    instead, with the failure in the local fluent ``FAILURE``."""
    if isinstance(catch, str):
        catch = (catch,)
    kw = {"catch": tuple(catch)} if catch is not None else None
    return Node("with-failure-handler", (), (body, handler), kw)


def swap_plan(new_plan: Any, target: str) -> Node:
    """SWAP-PLAN: evaluate ``new_plan`` (a node, or a call of a registered plan generator) and
    install it as the body of the nearest named subplan ``target``; a running target is
    evaporated and restarted with the new plan."""
    return Node("swap-plan", (new_plan, target))


def at_location(loc: Any, body: Node, name: str | None = None, priority: int = 0) -> Node:
    """Perform ``body`` at location ``loc`` (at location ⟨x,y⟩ p): owns WHEELS, achieves
    ``(LOC ROBOT loc)`` from the plan library, runs ``body``, and repeats both after an
    interruption. ``name`` makes it addressable by ``:order`` constraints and schedulers."""
    kw: dict[str, Any] = {"priority": priority}
    if name is not None:
        kw["name"] = name
    return Node("at-location", (loc,), (body,), kw)


def achieve(goal: Any) -> Node:
    """Achieve ``goal`` with the plan the plan library has for it (reduce achieve g p)."""
    return Node("achieve", (goal,))


def perceive(goal: Any) -> Node:
    """Perceive ``goal`` with the plan the plan library has for it."""
    return Node("perceive", (goal,))


def maintain(goal: Any) -> Node:
    """Maintain ``goal`` with the plan the plan library has for it."""
    return Node("maintain", (goal,))


def pm_call(module: str, **params: Any) -> Node:
    """Activate the process module registered as ``module`` and wait for its success or failure.

    Parameters that are fluent expressions are passed as fluents (output/feedback fluents such as
    ``:done``); wrap them in ``value_of`` to pass their current value. Evaporation deactivates
    the module.
    """
    return Node("pm-call", (module,), (), params)


def prim(name: str, *args: Any, **kwargs: Any) -> Node:
    """Call the instantaneous primitive registered as ``name`` (e.g. ROBOT-STOP, UPDATE-DESIG)."""
    return Node("prim", (name, *args), (), kwargs)


def set_fluent(name: Any, value: Any) -> Node:
    """Assign the value of ``value`` to the fluent ``name``."""
    return Node("set-fluent", (name, value))


def pulse(name: Any, value: Any = True) -> Node:
    """Pulse the fluent ``name``: ``value`` for one interpreter cycle."""
    return Node("pulse", (name, value))


def set_state(key: Any, value: Any) -> Node:
    """Record the execution state of restartable step ``key`` in the state store."""
    return Node("set-state", (key, value))


def drive(target: Any, source: Any, body: Node) -> Node:
    """While ``body`` runs, the fluent ``target`` follows the fluent ``source`` (Fig. 3.12's DRIVE)."""
    return Node("drive", (target, source), (body,))


def no_op() -> Node:
    """Do nothing and succeed (the book's DUMMY placeholder)."""
    return Node("no-op")


def top_level(name: str, body: Node) -> Node:
    """The root of a spawned plan; its only child is the plan itself."""
    return Node("top-level", (name,), (body,))


_DERIVED: dict[Hashable, tuple[tuple[Node, ...], Node]] = {}
_DERIVED_MAX = 4096


def derived_plan(key: Hashable, sources: tuple[Node, ...], build: Callable[[], Node]) -> Node:
    """``build()``: a plan made from the plan nodes ``sources`` (and what ``key`` says), built
    once per source objects and then shared.

    Plans are immutable data, so a plan made from the same nodes is the same plan; nodes are
    not hashable, so it is kept by their identity (the entry holds the sources, so no id is
    reused while it stands). A projection starts hundreds of controllers that reduce the same
    at-locations and start the same plan adaptors: this spares building their trees anew.
    A ``key`` that is not hashable (a goal made of a dict) builds every time."""
    try:
        k = (key, *[id(n) for n in sources])
        hit = _DERIVED.get(k)
    except TypeError:
        return build()
    if hit is not None and all(a is b for a, b in zip(hit[0], sources)):
        return hit[1]
    node = build()
    if len(_DERIVED) >= _DERIVED_MAX:
        _DERIVED.clear()
    _DERIVED[k] = (sources, node)
    return node


_NO_NAMES: frozenset[str] = frozenset()


def names_below(node: Node) -> frozenset[str]:
    """The names a lookup by name can find in ``node``'s subtree (itself included): the tags
    of named subplans and of named at-locations (a top-level node's name is not looked up).

    Kept on every node, so :func:`~.query.find_named` descends only into subtrees that hold
    the name: a revised plan shares its unchanged subtrees, which then know their names
    already, and the courier looks its subplans up by name at every revision."""
    names = node._names
    if names is not None:
        return names
    pending = [node]  # a stack, not recursion: names below the children first
    while pending:
        n = pending[-1]
        missing = [c for c in n.children if c._names is None]
        if missing:
            pending.extend(missing)
            continue
        pending.pop()
        if n._names is not None:  # reached twice (a subtree shared by two parents)
            continue
        kind = n.kind
        own = n.args[0] if kind == "named" else n.get("name") if kind == "at-location" else None
        children = n.children
        if not children:
            below = _NO_NAMES
        elif len(children) == 1:
            below = children[0]._names or _NO_NAMES
        else:
            below = frozenset().union(*[c._names or _NO_NAMES for c in children])
        n._names = below | {own} if own is not None and own not in below else below
    return node._names or _NO_NAMES


def _walk(node: Node) -> Iterator[Node]:
    """Every node below ``node`` (itself included), preorder; a stack, not nested generators
    (the courier's plan is walked at every revision)."""
    stack = [node]
    while stack:
        n = stack.pop()
        yield n
        stack.extend(reversed(n.children))
