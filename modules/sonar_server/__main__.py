from modules.sonar_server.node import SonarServer
from tcx.module import run_module

run_module(SonarServer)
