from modules.hli.node import Hli
from tcx.module import run_module

run_module(Hli)
