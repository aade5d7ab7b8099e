"""nl_server: interprets mail as speech acts against the SATD map; generates the robot's replies."""

from modules.nl_server.node import NlServer
from tcx.module import run_module

run_module(NlServer)
