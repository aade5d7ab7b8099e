"""email_server: announces the robot's new mail, keeps it until acknowledged, sends replies."""

from modules.email_server.node import EmailServer
from tcx.module import run_module

run_module(EmailServer)
