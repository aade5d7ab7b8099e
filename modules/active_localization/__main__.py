"""active_localization: relative moves that minimise the expected pose uncertainty (§3.1.1, §6.4.4)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per module: the machine has two
os.environ.setdefault("OMP_NUM_THREADS", "1")

from modules.active_localization.node import ActiveLocalization
from tcx.module import run_module

run_module(ActiveLocalization)
