"""What the stub's clients share with it: where it listens, where it stores, what it publishes."""

from __future__ import annotations

import os
from pathlib import Path

from tcx import keys

DELIVERED = keys.data("mail_stub", "delivered")
DEFAULT_PORT = 2525


def smtp_port(param: int = 0) -> int:
    """The stub's port: the parameter if set, else `RHINO_SMTP_PORT`, else 2525."""
    return int(param or os.environ.get("RHINO_SMTP_PORT") or DEFAULT_PORT)


def mail_root() -> Path:
    """`<run dir>/mail`: `RHINO_RUN_DIR` (tests), else the launch's `RHINO_RUN`, else ./run."""
    run = (
        os.environ.get("RHINO_RUN_DIR")
        or os.environ.get("RHINO_RUN")
        or Path(__file__).resolve().parents[2] / "run"
    )
    return Path(run).resolve() / "mail"
