"""door_estimator: door opening angles by template matching of laser scans (§2.3.1)."""

import os

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # one core per module: the machine has two
os.environ.setdefault("OMP_NUM_THREADS", "1")

from modules.door_estimator.node import DoorEstimatorNode
from tcx.module import run_module

run_module(DoorEstimatorNode)
