from modules.base_server.node import BaseServer
from tcx.module import run_module

run_module(BaseServer)
