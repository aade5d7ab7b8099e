from modules.pantilt_server.node import PanTiltServer
from tcx.module import run_module

run_module(PanTiltServer)
