"""Sub-plan macros that expand into ordinary plan nodes (book 3.2.2, Fig. 3.12).

``ip_pipeline`` is the IMAGE-PROCESSING-PIPELINE macro: a data-flow program of image
operators. It expands exactly the way the book describes – connections become shared local
fluents (one operator writes the fluent the next one reads), each step starts its operator (a
process module) and waits for its ``done`` fluent, the pipeline output is DRIVEn by the last
step's output fluent, and step-to-step connections become ``:order`` constraints of a
partial-order ``plan`` so a step runs only after the steps producing its inputs completed. The
expansion is plain data, so it prints, can be matched, and can be revised like any plan.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from .expr import ref, value_of
from .nodes import Node, drive, named, plan, pm_call, seq, wait_for, with_local_fluents

INPUT, OUTPUT = ":INPUT", ":OUTPUT"


@dataclass(frozen=True)
class IPStep:
    """One pipeline step: ``module`` is the operator's process module, ``outputs`` its ports."""

    name: str
    module: str
    outputs: tuple[str, ...]
    params: tuple[tuple[str, Any], ...]


def ip_step(name: str, module: str, /, outputs: tuple[str, ...] = (), **params: Any) -> IPStep:
    """A step ``name`` running process module ``module`` with constant ``params``."""
    return IPStep(name, module, tuple(outputs), tuple(params.items()))


def _fluent_name(step: str, port: str) -> str:
    return f"{step.lower()}-{port.lower()}-fl"


def ip_pipeline(
    name: str,
    *,
    inputs: dict[str, str],
    outputs: dict[str, str],
    steps: list[IPStep],
    connections: list[tuple[tuple[str, str], tuple[str, str]]],
) -> Node:
    """Expand an image-processing pipeline.

    ``inputs`` / ``outputs`` map interface ports to fluent names (``{"IMAGE": "img-in"}``);
    ``connections`` are ``((source, port), (destination, port))`` with ``:INPUT`` / ``:OUTPUT``
    for the interface, e.g. ``((":INPUT", "IMAGE"), ("CREATE-ROI", "IMAGE"))``.
    """
    by_name = {s.name: s for s in steps}
    into: dict[str, dict[str, Any]] = {s.name: {} for s in steps}
    order: list[tuple[str, str]] = []
    drives: list[tuple[str, str]] = []
    for (src, src_port), (dst, dst_port) in connections:
        if src == INPUT:
            source_fluent = inputs[src_port]
        else:
            if src_port not in by_name[src].outputs:
                raise ValueError(f"{src} has no output port {src_port}")
            source_fluent = _fluent_name(src, src_port)
            if dst != OUTPUT and (src, dst) not in order:
                order.append((src, dst))
        if dst == OUTPUT:
            drives.append((outputs[dst_port], source_fluent))
            continue
        port = dst_port.lower()
        if port in into[dst]:
            raise ValueError(f"{dst} input {dst_port} connected twice")
        into[dst][port] = value_of(ref(source_fluent))

    decls: list[tuple[str, Any]] = []
    subplans = []
    for step in steps:
        done = _fluent_name(step.name, "done")
        decls.append((done, False))
        params: dict[str, Any] = dict(into[step.name])
        params.update(step.params)
        for port in step.outputs:
            decls.append((_fluent_name(step.name, port), False))
            params[f"{port.lower()}-out"] = ref(_fluent_name(step.name, port))
        params["done"] = ref(done)
        subplans.append(named(step.name, seq(pm_call(step.module, **params), wait_for(ref(done)))))

    body = plan(*subplans, order=order)
    for target, source in reversed(drives):
        body = drive(ref(target), ref(source), body)
    return named(name, with_local_fluents(decls, body))
