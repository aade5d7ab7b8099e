"""Where the project's files are (the run directory is `tcx.config.run_dir`)."""

from __future__ import annotations

from tcx.config import PROJECT_ROOT as ROOT
from tcx.config import run_dir

DEPLOY = ROOT / "deploy"
SUPERVISORD_CONF = DEPLOY / "supervisord.conf"

__all__ = ["DEPLOY", "ROOT", "SUPERVISORD_CONF", "run_dir"]
