"""Plan transformation: revision rules "if cond then transform P at cp into P'" (book 3.4.2).

A :class:`RevisionRule` has a name, an applicability test that returns the matches (each with
the code path of the subplan to revise and the pattern bindings) and a transformation that
returns the new subplan for a match – or several ``(path, new_subplan)`` substitutions, like the
book's rules with more than one *transform ... at ... into* clause.

Rules rewrite plain trees (:meth:`RevisionRule.apply`) and running plans
(:func:`revise_running`): each substitution is installed with
:meth:`~.interpreter.Interpreter.swap_plan`, which evaporates what runs at that path and
starts the new subplan there; restartable plans then skip the steps they already did.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from .nodes import Node
from .query import Match, walk

if TYPE_CHECKING:
    from .kernel import Kernel
    from .tasks import Task

Path = tuple[int, ...]
Replacement = tuple[Path, Node]


def replace_at(root: Node, path: Sequence[int], new: Node) -> Node:
    """A copy of ``root`` with the subplan at ``path`` replaced (unchanged subtrees are shared)."""
    if not path:
        return new
    head, rest = path[0], tuple(path[1:])
    return root.with_child(head, replace_at(root.children[head], rest, new))


def remove_child(node: Node, index: int) -> Node:
    children = list(node.children)
    del children[index]
    return node.replace(children=children)


def insert_child(node: Node, index: int, child: Node) -> Node:
    children = list(node.children)
    children.insert(index, child)
    return node.replace(children=children)


def without_step(plan_node: Node, index: int) -> Node:
    """A ``plan`` without its step ``index`` and without the ``:order`` constraints on the names
    defined inside that step."""
    step = plan_node.children[index]
    gone = {n.name for _, n in walk(step) if n.name is not None}
    order = tuple((a, b) for a, b in plan_node.get("order", ()) if a not in gone and b not in gone)
    children = [c for i, c in enumerate(plan_node.children) if i != index]
    return plan_node.replace(children=children, kwargs={**plan_node.params, "order": order})


@dataclass
class RevisionRule:
    """``applicable(plan)`` → matches (a Match, a list of them, or None/empty);
    ``transform(plan, match)`` → the new subplan for ``match.path`` or ``[(path, node), ...]``."""

    name: str
    applicable: Callable[[Node], Any]
    transform: Callable[[Node, Match], Node | Sequence[Replacement]]

    def matches(self, plan: Node) -> list[Match]:
        found = self.applicable(plan)
        if not found:
            return []
        return [found] if isinstance(found, Match) else list(found)

    def replacements(self, plan: Node, match: Match) -> list[Replacement]:
        out = self.transform(plan, match)
        if isinstance(out, Node):
            return [(tuple(match.path), out)]
        return [(tuple(p), n) for p, n in out]

    def apply(self, plan: Node) -> Node | None:
        """The plan revised at the first match, or None if the rule does not apply."""
        found = self.matches(plan)
        if not found:
            return None
        for path, node in _ordered(self.replacements(plan, found[0])):
            plan = replace_at(plan, path, node)
        return plan


def _ordered(replacements: list[Replacement]) -> list[Replacement]:
    paths = [p for p, _ in replacements]
    for i, a in enumerate(paths):
        for b in paths[i + 1 :]:
            if a[: len(b)] == b or b[: len(a)] == a:
                raise ValueError(f"overlapping substitutions at {a} and {b}")
    return replacements


def revise_running(ip: Kernel, task: Task, rule: RevisionRule) -> bool:
    """Apply ``rule`` to the running plan of ``task`` (usually a top-level task) in place.

    Returns False if the rule does not apply. Paths are relative to ``task.node``.
    """
    found = rule.matches(task.node)
    if not found:
        return False
    replacements = _ordered(rule.replacements(task.node, found[0]))
    for path, node in replacements:  # all or nothing: a substitution that would be refused
        ip.check_plan(node, task, path)  # is refused before any of them is installed
    for path, node in replacements:
        ip.swap_plan(task, node, path)
    return True
