"""Where the project's files and the run directory are."""

from __future__ import annotations

import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DEPLOY = ROOT / "deploy"
SUPERVISORD_CONF = DEPLOY / "supervisord.conf"


def run_dir() -> Path:
    """The run directory (logs, supervisor socket, pid file): `RHINO_RUN_DIR` or ./run of the project."""
    return Path(os.environ.get("RHINO_RUN_DIR") or ROOT / "run").resolve()
