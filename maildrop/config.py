"""The conventions the stub and its clients must agree on without talking: the mail domain, the
address and port the stub listens on, and where the Maildirs are.

Deliberately plain (environment and defaults only), so that a CLI command can find the
Maildirs and the port without a bus.
"""

from __future__ import annotations

import os
from pathlib import Path

DOMAIN = "a-wing.local"
HOST = "127.0.0.1"  # the stub listens on loopback only
DEFAULT_PORT = 2525


def smtp_port(param: int = 0) -> int:
    """The stub's port: the parameter if set, else `RHINO_SMTP_PORT`, else 2525."""
    return int(param or os.environ.get("RHINO_SMTP_PORT") or DEFAULT_PORT)


def mail_root() -> Path:
    """`<run dir>/mail`: `RHINO_RUN_DIR` (tests), else the launch's `RHINO_RUN`, else ./run."""
    run = (
        os.environ.get("RHINO_RUN_DIR")
        or os.environ.get("RHINO_RUN")
        or Path(__file__).resolve().parents[1] / "run"
    )
    return Path(run).resolve() / "mail"
