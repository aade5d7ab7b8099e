from modules.buttons_server.node import ButtonsServer
from tcx.module import run_module

run_module(ButtonsServer)
