"""Whether a process id names a live process (shared by launch and the Recipe's image store)."""

from __future__ import annotations

import os


def pid_alive(pid: int) -> bool:
    """True for a running process (also one of another user); a zombie — a child whose parent
    has not reaped it yet, as after supervisord exited — counts as gone."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[0] != "Z"
    except OSError:  # gone since kill(0); or no /proc at all (not Linux), where kill(0) is all there is
        return not os.path.isdir("/proc")
