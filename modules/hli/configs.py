"""The HLI's memory of module configurations, kept in the run directory across generations.

A module publishes what others configured in it (`rhino/<module>/config`); the HLI hands it
back after restarting the module. When supervisord itself died, every module and the HLI
died with it and the keeper started them all again (the next `RHINO_GENERATION`): the new
HLI then reads what the last generation's modules had published and restores each of them
as it comes up, so the localization keeps its pose and colli its travel mode. Within one
generation (the HLI alone restarted) the modules are still running: it asks them instead.
"""

from __future__ import annotations

import json
import logging
import os
from pathlib import Path
from typing import Any

log = logging.getLogger(__name__)
STORE = "hli.configs.json"


class ConfigStore:
    def __init__(self, path: Path, generation: int) -> None:
        self.path, self.generation = path, generation

    def load(self) -> dict[str, Any]:
        """The configurations of an earlier generation (empty for this generation's, or none)."""
        try:
            saved = json.loads(self.path.read_text())
            if int(saved["generation"]) < self.generation and isinstance(saved["configs"], dict):
                return dict(saved["configs"])
        except FileNotFoundError:
            pass
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("module configurations in %s unreadable: %s", self.path.name, exc)
        return {}

    def save(self, configs: dict[str, Any]) -> None:
        tmp = self.path.with_name(f".{self.path.name}.tmp")
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
        with os.fdopen(fd, "w") as fh:
            json.dump({"generation": self.generation, "configs": configs}, fh, default=repr)
        os.replace(tmp, self.path)
