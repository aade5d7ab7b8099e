from tcx.module import run_module
from world.node import WorldNode

run_module(WorldNode)
