"""The functional modules that `--inproc` hosts in one process (the same classes the
per-module processes of deploy/supervisord.conf run)."""

from __future__ import annotations

import importlib

from tcx.module import Module

MODULES: dict[str, str] = {
    "map_server": "modules.map_server.node:MapServer",
    "base_server": "modules.base_server.node:BaseServer",
    "laser_server": "modules.laser_server.node:LaserServer",
    "sonar_server": "modules.sonar_server.node:SonarServer",
    "camera_server": "modules.camera_server.node:CameraServer",
    "pantilt_server": "modules.pantilt_server.node:PanTiltServer",
    "buttons_server": "modules.buttons_server.node:ButtonsServer",
    "speech_server": "modules.speech_server.node:SpeechServer",
    "mail_stub": "modules.mail_stub.node:MailStub",
    "email_server": "modules.email_server.node:EmailServer",
    "nl_server": "modules.nl_server.node:NlServer",
    "localization": "modules.localization.node:Localization",
    "door_estimator": "modules.door_estimator.node:DoorEstimatorNode",
    "planner": "modules.planner.node:PlannerNode",
    "colli": "modules.colli.node:Colli",
    "active_localization": "modules.active_localization.node:ActiveLocalization",
    "recipe": "modules.recipe.capture.node:CaptureServer",
    "src_agent": "src_agent.node:SrcAgent",
}


def module_class(name: str) -> type[Module]:
    path, _, cls = MODULES[name].partition(":")
    return getattr(importlib.import_module(path), cls)
