from modules.laser_server.node import LaserServer
from tcx.module import run_module

run_module(LaserServer)
