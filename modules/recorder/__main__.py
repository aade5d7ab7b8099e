from modules.recorder.node import Recorder
from tcx.module import run_module

run_module(Recorder)
