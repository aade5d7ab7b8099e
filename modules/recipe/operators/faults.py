"""Fault injection for the watchdog: operators that stall or crash their processing server.

The capture server restarts a processing server that hangs or crashes (book §2.3.1); these
operators make it do so on purpose, for tests and demonstrations. Load them only then.
"""

from __future__ import annotations

import os
import time

from modules.recipe.operators import OpInput, OpResult, Params


def _stall(inp: OpInput, p: Params) -> OpResult:
    """Block the server's loop for `seconds` (beyond the hang timeout, the watchdog steps in)."""
    seconds = p.num("seconds", 1.0, 0.0, 120.0)
    p.done()
    time.sleep(seconds)
    return OpResult(data={"stalled": seconds})


def _crash(inp: OpInput, p: Params) -> OpResult:
    """End the server's process at once, as a segmentation fault in an OpenCV routine would."""
    p.done()
    os._exit(70)


OPERATORS = {"stall": _stall, "crash": _crash}
