"""Argument types the commands share (argparse `type=` callables).

Plain argparse, nothing else: every command's `register` uses these when `rhino` starts.
"""

from __future__ import annotations

import argparse


def positive(text: str) -> float:
    """A speed or a rate: a number in (0, 1000]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not 0 < value <= 1000:
        raise argparse.ArgumentTypeError("must be in (0, 1000]")
    return value
