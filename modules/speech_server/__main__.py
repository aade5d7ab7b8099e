from modules.speech_server.node import SpeechServer
from tcx.module import run_module

run_module(SpeechServer)
