"""The sonar server process: forwards the ring's readings; can be switched off (travel modes)."""

from __future__ import annotations

from typing import Any

from tcx import topics
from tcx.messages import SonarScan
from tcx.module import Module


class SonarServer(Module):
    """Publishes the 24 sonar ranges on rhino/sonar_server/scan while enabled."""

    NAME = "sonar_server"
    PARAMS = {"enabled": True}

    def setup(self) -> None:
        self.published = 0
        self.bus.on(topics.HW_SONAR, self._on_scan, latest=True)

    def on_params_changed(self, names: set[str]) -> None:
        self.publish_config({"enabled": self.params["enabled"]})  # colli's travel mode switches sonars

    def restore(self, config: dict[str, Any]) -> None:
        self.params["enabled"] = bool(config.get("enabled", True))

    def _on_scan(self, msg: SonarScan, _key: str) -> None:
        if len(msg.ranges) != 24 * 4:
            self.bus.count_malformed(topics.HW_SONAR.key, ValueError("expected 24 float32 ranges"))
            return
        if self.params["enabled"]:
            self.published += 1
            self.bus.send(topics.SONAR, msg)

    def info(self) -> dict[str, Any]:
        return {"enabled": self.params["enabled"], "published": self.published}
