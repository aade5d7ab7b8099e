from src_agent.node import SrcAgent
from tcx.module import run_module

run_module(SrcAgent)
