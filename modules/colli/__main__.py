"""colli: ROBOT-GOTO by the dynamic window approach along the planner's navigation functions
(§2.3.1, §3.2.1)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per module: the machine has two
os.environ.setdefault("OMP_NUM_THREADS", "1")

from modules.colli.node import Colli
from tcx.module import run_module

run_module(Colli)
