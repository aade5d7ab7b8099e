from modules.camera_server.node import CameraServer
from tcx.module import run_module

run_module(CameraServer)
