"""Which heartbeats the HLI believes: a module's own, from its own process.

A heartbeat on `rhino/<module>/status` keeps a module from being restarted as hung, so a
forged one hides a hang (tried on the open bus: 8.5 s of a stopped module went unnoticed). The
HLI takes a heartbeat for module `m` only if it came on m's own key, names `m`, and carries the
pid of the process supervisord runs m in (learned from supervisord whenever m comes up; until it
is known, the key and name checks alone). The router's access control keeps processes without a
certificate off the bus (`rhino up --secure`); this keeps any other process's pid out.
"""

from __future__ import annotations

from tcx.messages import Status


class HeartbeatCheck:
    """The pids the modules run in, and the verdict on a heartbeat."""

    def __init__(self) -> None:
        self.pid_of: dict[str, int] = {}
        self.refused: dict[str, int] = {}  # per module, heartbeats not believed

    def learn(self, name: str, pid: int | None) -> None:
        """`name` runs in process `pid` (supervisord says so); None or 0: not known."""
        if pid:
            self.pid_of[name] = pid
        else:
            self.pid_of.pop(name, None)

    def refuse(self, msg: Status, key_module: str) -> str | None:
        """Why the heartbeat `msg` that came on `key_module`'s key is not believed, or None."""
        reason = None
        if msg.name != key_module:
            reason = f"a heartbeat naming {msg.name!r} on {key_module!r}'s key"
        elif msg.name in self.pid_of and msg.pid != self.pid_of[msg.name]:
            own = self.pid_of[msg.name]
            reason = f"a heartbeat of {msg.name} from pid {msg.pid} ({msg.name} runs as pid {own})"
        if reason is not None:
            self.refused[key_module] = self.refused.get(key_module, 0) + 1
        return reason
