"""Reading a composed YAML node tree with the line number of every value at hand.

The scenario loader must name the offending key *and its line* for any mistake in a file,
before the world starts. `yaml.safe_load` forgets where values came from, so the loader walks
the composed node tree instead; `Node` wraps one node with its key path and offers typed
accessors that raise `ScenarioError` (and only that) for anything unexpected.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable
from typing import Any

import yaml
from yaml.constructor import SafeConstructor

CLOCK_RE = re.compile(r"^([01]?\d|2[0-3]):([0-5]\d)(?::([0-5]\d))?$")
DAY = 86400


class ScenarioError(ValueError):
    """A scenario file that cannot be run: names the source, the YAML line and the key."""

    def __init__(self, source: str, line: int, key: str, problem: str) -> None:
        self.source, self.line, self.key, self.problem = source, line, key, problem
        super().__init__(f"{source}:{line}: {key}: {problem}")


def compose(text: str, source: str) -> Node:
    """Parse `text` into a node tree; YAML syntax errors become `ScenarioError` with their line."""
    try:
        root = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else 1
        raise ScenarioError(source, line, "(yaml)", f"not valid YAML: {exc.problem or exc}") from exc
    except (yaml.YAMLError, RecursionError) as exc:
        raise ScenarioError(source, 1, "(yaml)", f"not valid YAML: {exc}") from exc
    if root is None:
        raise ScenarioError(source, 1, "(document)", "empty scenario")
    return Node(root, "", source)


class Node:
    """One YAML node, its dotted key path (`events[2].door`) and the file it came from."""

    def __init__(self, node: yaml.Node, path: str, source: str) -> None:
        self.node, self.path, self.source = node, path, source

    @property
    def line(self) -> int:
        return self.node.start_mark.line + 1

    def error(self, problem: str) -> ScenarioError:
        return ScenarioError(self.source, self.line, self.path or "(document)", problem)

    def _child(self, node: yaml.Node, key: str) -> Node:
        return Node(node, f"{self.path}.{key}" if self.path else key, self.source)

    # ------------------------------------------------------------ containers
    def mapping(self, allowed: Iterable[str], required: Iterable[str] = ()) -> dict[str, Node]:
        """The entries of a mapping; unknown, duplicate or missing keys are errors."""
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"must be a mapping, got {self._describe()}")
        allowed = tuple(allowed)
        out: dict[str, Node] = {}
        for knode, vnode in self.node.value:
            if not (isinstance(knode, yaml.ScalarNode) and knode.tag == "tag:yaml.org,2002:str"):
                raise Node(knode, self.path, self.source).error("keys must be plain names")
            key = knode.value
            child = self._child(vnode, key)
            if key not in allowed:
                raise Node(knode, child.path, self.source).error(
                    f"unknown key (expected one of: {', '.join(allowed)})"
                )
            if key in out:
                raise Node(knode, child.path, self.source).error("duplicate key")
            out[key] = child
        for key in required:
            if key not in out:
                raise self.error(f"missing required key {key!r}")
        return out

    def sequence(self) -> list[Node]:
        if not isinstance(self.node, yaml.SequenceNode):
            raise self.error(f"must be a list, got {self._describe()}")
        return [Node(n, f"{self.path}[{i}]", self.source) for i, n in enumerate(self.node.value)]

    def dict_items(self) -> list[tuple[str, Node]]:
        """A mapping with free-form keys (validated by the caller), in file order."""
        if not isinstance(self.node, yaml.MappingNode):
            raise self.error(f"must be a mapping, got {self._describe()}")
        seen: set[str] = set()
        out = []
        for knode, vnode in self.node.value:
            if not isinstance(knode, yaml.ScalarNode):
                raise Node(knode, self.path, self.source).error("keys must be plain names")
            key = knode.value
            if key in seen:
                raise Node(knode, self._child(vnode, key).path, self.source).error("duplicate key")
            seen.add(key)
            out.append((key, self._child(vnode, key)))
        return out

    # ------------------------------------------------------------ scalars
    def scalar(self) -> Any:
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.error(f"must be a single value, got {self._describe()}")
        try:
            return SafeConstructor().construct_object(self.node, deep=True)
        except (yaml.YAMLError, ValueError, TypeError, OverflowError) as exc:
            raise self.error(f"bad value {self.node.value!r} ({exc})") from exc

    def raw(self) -> str:
        """The scalar's text as written (before YAML 1.1 would turn 12:30 into 750)."""
        if not isinstance(self.node, yaml.ScalarNode):
            raise self.error(f"must be a single value, got {self._describe()}")
        return self.node.value

    def string(self) -> str:
        value = self.scalar()
        if not isinstance(value, str) or not value.strip():
            raise self.error(f"must be a non-empty text, got {self.node.value!r}")
        return value

    def choice(self, choices: Iterable[str], what: str = "value") -> str:
        choices = tuple(choices)
        value = self.raw()
        if value not in choices:
            shown = ", ".join(choices) if len(choices) <= 12 else ", ".join(choices[:12]) + ", ..."
            raise self.error(f"unknown {what} {value!r} (expected one of: {shown})")
        return value

    def boolean(self) -> bool:
        value = self.scalar()
        if not isinstance(value, bool):
            raise self.error(f"must be true or false, got {self.node.value!r}")
        return value

    def number(self, lo: float | None = None, hi: float | None = None, lo_open: bool = False) -> float:
        value = self.scalar()
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.error(f"must be a number, got {self.node.value!r}")
        try:
            x = float(value)
        except OverflowError as exc:
            raise self.error(f"number {self.node.value!r} out of range") from exc
        if not math.isfinite(x):
            raise self.error(f"must be a finite number, got {self.node.value!r}")
        if lo is not None and (x < lo or (lo_open and x == lo)):
            raise self.error(f"must be {'>' if lo_open else '>='} {lo:g}, got {x:g}")
        if hi is not None and x > hi:
            raise self.error(f"must be <= {hi:g}, got {x:g}")
        return x

    def integer(self, lo: int, hi: int) -> int:
        value = self.scalar()
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(f"must be a whole number, got {self.node.value!r}")
        if not lo <= value <= hi:
            raise self.error(f"must be between {lo} and {hi}, got {value}")
        return value

    def is_clock(self) -> bool:
        return isinstance(self.node, yaml.ScalarNode) and CLOCK_RE.match(self.node.value) is not None

    def clock(self) -> int:
        """A time of day "HH:MM" or "HH:MM:SS" as seconds after midnight."""
        text = self.raw()
        m = CLOCK_RE.match(text)
        if m is None:
            raise self.error(f'must be a time of day "HH:MM", got {text!r}')
        return int(m.group(1)) * 3600 + int(m.group(2)) * 60 + int(m.group(3) or 0)

    def numbers(self, n: int) -> list[float]:
        items = self.sequence()
        if len(items) != n:
            raise self.error(f"must be a list of {n} numbers, got {len(items)} entries")
        return [item.number() for item in items]

    def _describe(self) -> str:
        if isinstance(self.node, yaml.MappingNode):
            return "a mapping"
        if isinstance(self.node, yaml.SequenceNode):
            return "a list"
        return repr(self.node.value)


def format_clock(seconds: float) -> str:
    """Seconds after midnight as "HH:MM:SS" (wrapping at midnight)."""
    s = int(math.floor(seconds)) % DAY
    return f"{s // 3600:02d}:{s % 3600 // 60:02d}:{s % 60:02d}"
