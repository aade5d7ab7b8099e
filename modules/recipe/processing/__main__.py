"""recipe_<name>: an image processing server; the capture server starts and watches it (§2.3.1)."""

from modules.recipe.processing.node import ProcessingServer
from tcx.module import run_module

run_module(ProcessingServer)
