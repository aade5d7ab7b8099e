"""Process facts and duties shared by every Rhino process: is a pid alive, dying with the
supervisor, and the pid files by which `rhino down` finds whatever a run left behind.

A module started by supervisord dies with it (`die_with_parent`): a killed supervisord once
left 21 orphans running with nobody to restart them. Each supervised process also writes
`<run dir>/pids/<name>.pid` ("pid start-time"), removed at a clean exit, so `rhino down`
stops processes that outlived their supervisor and `rhino up` refuses to start over them;
the start time tells a recycled pid from the process that wrote the file.
"""

from __future__ import annotations

import ctypes
import logging
import os
import signal
from pathlib import Path

log = logging.getLogger(__name__)
PR_SET_PDEATHSIG = 1
PIDS = "pids"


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


def start_time(pid: int) -> str | None:
    """The kernel's start time of `pid` (clock ticks since boot), None if unknown."""
    try:
        with open(f"/proc/{pid}/stat") as fh:
            return fh.read().split(")")[-1].split()[19]
    except (OSError, IndexError):
        return None


def die_with_parent(sig: int = signal.SIGTERM) -> None:
    """Have the kernel send `sig` to this process when its parent dies (Linux; elsewhere nothing).

    Called first thing by every module process: supervisord's children then stop cleanly
    (SIGTERM, within 2 s) when supervisord is killed, and the keeper starts a whole system
    again. A parent that died before the call leaves us adopted: we stop at once."""
    supervised = bool(os.environ.get("SUPERVISOR_ENABLED"))
    parent = os.getppid()
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) != 0:
            log.warning("prctl(PR_SET_PDEATHSIG) failed: errno %d", ctypes.get_errno())
            return
    except (OSError, AttributeError):  # no prctl (not Linux)
        return
    if os.getppid() != parent or (supervised and parent == 1):
        os.kill(os.getpid(), sig)


def pid_dir(run: Path) -> Path:
    return run / PIDS


def write_pid_file(run: Path, name: str) -> Path:
    """Record this process as `name` of the system in `run` (0600 in a 0700 directory)."""
    folder = pid_dir(run)
    folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    path = folder / f"{name}.pid"
    tmp = path.with_name(f".{path.name}.{os.getpid()}")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as fh:
        fh.write(f"{os.getpid()} {start_time(os.getpid()) or '-'}\n")
    os.replace(tmp, path)
    return path


def remove_pid_file(path: Path) -> None:
    """Remove our pid file (only if it is still ours: a restarted namesake may have replaced it)."""
    try:
        pid = int(path.read_text().split()[0])
    except (OSError, ValueError, IndexError):
        return
    if pid == os.getpid():
        path.unlink(missing_ok=True)


def live_pids(run: Path) -> dict[str, int]:
    """name → pid of every process a pid file in `run` names that is still that process."""
    out: dict[str, int] = {}
    folder = pid_dir(run)
    for path in sorted(folder.glob("*.pid")) if folder.is_dir() else []:
        try:
            pid_text, started = path.read_text().split()[:2]
            pid = int(pid_text)
        except (OSError, ValueError):
            continue
        if pid != os.getpid() and pid_alive(pid) and started in ("-", start_time(pid)):
            out[path.stem] = pid
    return out
