"""Where the project's files are (the run and data directories are `tcx.config`'s)."""

from __future__ import annotations

from tcx.config import PROJECT_ROOT as ROOT
from tcx.config import data_dir, run_dir

DEPLOY = ROOT / "deploy"
SUPERVISORD_CONF = DEPLOY / "supervisord.conf"

__all__ = ["DEPLOY", "ROOT", "SUPERVISORD_CONF", "data_dir", "run_dir"]
