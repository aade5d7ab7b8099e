"""planner: value-iteration navigation functions and travel costs on the A-wing grid (§2.3.1, §5.1)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per module: the machine has two
os.environ.setdefault("OMP_NUM_THREADS", "1")

from modules.planner.node import PlannerNode
from tcx.module import run_module

run_module(PlannerNode)
