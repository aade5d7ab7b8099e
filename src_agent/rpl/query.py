"""Pattern-directed retrieval of subplans (book 3.3.1: inferences as syntactic matching).

Plans are trees of :class:`~.nodes.Node`; this module finds subplans and returns their code
paths – the tuple of child indices from the root – so that schedulers ("all at-location
subplans and their locations"), revision rules ("the named subplan NAV-STEP", "the achieve goal
of this subplan") and the interpreter's :meth:`~.interpreter.Interpreter.swap_plan` address the
same place.

Patterns are ordinary data: strings beginning with ``?`` are variables (``?_`` matches anything
without binding), tuples match element-wise, and :func:`P` builds node patterns::

    find(plan, P("at-location", "?loc", name="?step"))   # -> [Match(path, node, {"?loc": ..}), ..]
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any

from .nodes import Node, names_below

GOAL_KINDS = ("achieve", "perceive", "maintain")
#: Constructs whose subplan is their (first) body: looking "through" them finds the purpose.
_WRAPPERS = (
    "named",
    "with-valve",
    "with-local-fluents",
    "with-cleanup",
    "with-failure-handler",
    "drive",
    "top-level",
)


@dataclass(frozen=True)
class Match:
    """A subplan found at ``path`` with the variable ``bindings`` of the pattern."""

    path: tuple[int, ...]
    node: Node
    bindings: dict[str, Any] = field(default_factory=dict)


class NodePattern:
    """Matches nodes of ``kind`` (None or a variable: any) whose leading args, given kwargs and
    (if given) children match."""

    __slots__ = ("kind", "args", "kwargs", "children")

    def __init__(
        self,
        kind: str | None,
        args: tuple[Any, ...],
        kwargs: dict[str, Any],
        children: tuple[Any, ...] | None,
    ):
        self.kind = kind
        self.args = args
        self.kwargs = kwargs
        self.children = children

    def match(self, node: Node, bindings: dict[str, Any]) -> bool:
        if self.kind is not None and not _unify(self.kind, node.kind, bindings):
            return False
        if len(self.args) > len(node.args):
            return False
        if not all(_unify(p, d, bindings) for p, d in zip(self.args, node.args)):
            return False
        params = node.params
        for key, pattern in self.kwargs.items():
            if key not in params or not _unify(pattern, params[key], bindings):
                return False
        if self.children is not None:
            if len(self.children) != len(node.children):
                return False
            if not all(_unify(p, c, bindings) for p, c in zip(self.children, node.children)):
                return False
        return True


def P(
    kind: str | None = None, *args: Any, children: tuple[Any, ...] | None = None, **kwargs: Any
) -> NodePattern:
    """Node pattern: ``P("named", "NAV-STEP")``, ``P("achieve", ("LOC", "ROBOT", "?xy"))``."""
    return NodePattern(kind, args, kwargs, children)


def _is_var(x: Any) -> bool:
    return isinstance(x, str) and len(x) > 1 and x[0] == "?"


def _unify(pattern: Any, datum: Any, bindings: dict[str, Any]) -> bool:
    if _is_var(pattern):
        if pattern == "?_":
            return True
        if pattern in bindings:
            return bool(bindings[pattern] == datum)
        bindings[pattern] = datum
        return True
    if isinstance(pattern, NodePattern):
        return isinstance(datum, Node) and pattern.match(datum, bindings)
    if isinstance(pattern, tuple):
        return (
            isinstance(datum, tuple)
            and len(pattern) == len(datum)
            and all(_unify(p, d, bindings) for p, d in zip(pattern, datum))
        )
    return bool(pattern == datum)


def unify(pattern: Any, datum: Any, bindings: dict[str, Any] | None = None) -> dict[str, Any] | None:
    """Bindings that make ``pattern`` match ``datum``, or None."""
    result = dict(bindings or {})
    return result if _unify(pattern, datum, result) else None


def walk(root: Node, path: tuple[int, ...] = ()) -> Iterator[tuple[tuple[int, ...], Node]]:
    """All subplans, preorder, with their paths."""
    stack = [(path, root)]
    while stack:
        path, node = stack.pop()
        yield path, node
        children = node.children
        for i in range(len(children) - 1, -1, -1):
            stack.append((path + (i,), children[i]))


def get_at(root: Node, path: tuple[int, ...]) -> Node:
    node = root
    for i in path:
        node = node.children[i]
    return node


def find(
    root: Node,
    pattern: Any = None,
    *,
    kind: str | None = None,
    name: str | None = None,
    where: Callable[[Node], bool] | None = None,
) -> list[Match]:
    """Every subplan that matches ``pattern`` and the ``kind`` / ``name`` / ``where`` filters."""
    found = []
    for path, node in walk(root):
        if kind is not None and node.kind != kind:
            continue
        if name is not None and node.name != name:
            continue
        if where is not None and not where(node):
            continue
        bindings: dict[str, Any] = {}
        if pattern is not None and not _unify(pattern, node, bindings):
            continue
        found.append(Match(path, node, bindings))
    return found


def find_named(root: Node, name: str) -> tuple[int, ...] | None:
    """Path of the first subplan named ``name`` (named subplan or named at-location), preorder."""
    # the preorder of walk() without its generator, into the subtrees that hold the name only
    # (`names_below`): the courier looks a name up at every revision and swap
    stack: list[tuple[tuple[int, ...], Node]] = [((), root)]
    while stack:
        path, node = stack.pop()
        if name is not None and name not in (node._names or names_below(node)):
            continue
        kind = node.kind
        if kind == "named":
            if node.args[0] == name:
                return path
        elif kind == "at-location":
            if node.get("name") == name:
                return path
        elif kind != "top-level" and name is None:  # Node.name is None for every other kind
            return path
        children = node.children
        for i in range(len(children) - 1, -1, -1):
            stack.append((path + (i,), children[i]))
    return None


def at_location_subplans(root: Node) -> list[Match]:
    """The at-location subplans with ``?loc`` and ``?name`` bound – what a scheduler collects."""
    return [
        Match(m.path, m.node, {"?loc": m.node.args[0], "?name": m.node.get("name")})
        for m in find(root, kind="at-location")
    ]


def goal_of(root: Node, path: tuple[int, ...] = ()) -> tuple[str, Any] | None:
    """The (kind, goal) a subplan serves: the goal node it is, or that its wrappers enclose."""
    node = get_at(root, path)
    while True:
        if node.kind in GOAL_KINDS:
            return node.kind, node.args[0]
        if node.kind in _WRAPPERS and node.children:
            node = node.children[0]
            continue
        return None


def goals(root: Node) -> list[Match]:
    """Every goal node (achieve / perceive / maintain) with ``?goal`` bound."""
    return [
        Match(m.path, m.node, {"?goal": m.node.args[0]})
        for m in find(root, where=lambda n: n.kind in GOAL_KINDS)
    ]
