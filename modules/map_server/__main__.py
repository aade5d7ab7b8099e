from modules.map_server.node import MapServer
from tcx.module import run_module

run_module(MapServer)
