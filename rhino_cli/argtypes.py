"""Argument types the commands share (argparse `type=` callables).

Plain argparse, nothing else: every command's `register` uses these when `rhino` starts.
"""

from __future__ import annotations

import argparse


def _in_range(text: str, high: float, what: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a {what}: {text!r}") from None
    if not 0 < value <= high:
        raise argparse.ArgumentTypeError(f"must be in (0, {high:g}]")
    return value


def positive(text: str) -> float:
    """A speed or a rate: a number in (0, 1000]."""
    return _in_range(text, 1000, "number")


def seconds(text: str) -> float:
    """A time limit or a horizon in seconds: (0, 86400]."""
    return _in_range(text, 86400, "number of seconds")


def seeds(text: str) -> list[int]:
    """A seed list: `0-19`, `3`, `0,4,7-9` (ranges inclusive, at most 10 000 seeds)."""
    out: list[int] = []
    for part in text.split(","):
        part = part.strip()
        lo, sep, hi = part.partition("-")
        try:
            first = int(lo)
            last = int(hi) if sep else first
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a seed or a range: {part!r} (e.g. 0-19)") from None
        if first < 0 or last < first:
            raise argparse.ArgumentTypeError(f"bad range {part!r}: seeds are ≥ 0 and ranges run upwards")
        if len(out) + last - first + 1 > 10_000:
            raise argparse.ArgumentTypeError("more than 10 000 seeds")
        out.extend(range(first, last + 1))
    return sorted(set(out))


def _whole(text: str, low: int, high: int | None, what: str = "") -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if value < low or (high is not None and value > high):
        raise argparse.ArgumentTypeError(
            f"must be in {low}..{high}{what}" if high else f"{what} are >= {low}"
        )
    return value


def count(text: str) -> int:
    """A positive whole number (workers, runs)."""
    return _whole(text, 1, 1024)


def samples(text: str) -> int:
    """How many execution scenarios to project: 1..100000."""
    return _whole(text, 1, 100_000, " (execution scenarios to project)")


def seed(text: str) -> int:
    """One seed: a whole number >= 0."""
    return _whole(text, 0, None, "seeds")


def port(text: str) -> int:
    """A TCP port: 0..65535 (0 lets the system pick one; the server prints which)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a port: {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError("must be in 0..65535")
    return value
