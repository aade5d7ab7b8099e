"""localization: Monte Carlo localization from laser scans and odometry (§2.3.1, §3.1.1)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per module: the machine has two
os.environ.setdefault("OMP_NUM_THREADS", "1")

from modules.localization.node import Localization
from tcx.module import run_module

run_module(Localization)
