"""recipe: the capture server — image store, tables, configuration, watchdog of the processing servers."""

from modules.recipe.capture.node import CaptureServer
from tcx.module import run_module

run_module(CaptureServer)
