"""Which heartbeats and configurations the HLI believes: a module's own, from its own process.

A heartbeat on `rhino/<module>/status` keeps a module from being restarted as hung, so a
forged one hides a hang (tried on the open bus: 8.5 s of a stopped module went unnoticed); a
configuration on `rhino/<module>/config` is handed back to the module after a restart, so a
forged one is "restored" into it (tried: a forged localization pose left the robot 5 m
mislocalized). The HLI takes either for module `m` only if it came on m's own key, names `m`,
and carries the pid of the process supervisord runs m in (learned from supervisord whenever m
comes up; until it is known, the key and name checks alone). The router's access control keeps
processes without a certificate off the bus (`rhino up --secure`); this keeps any other
process's pid out.
"""

from __future__ import annotations

from tcx.messages import ModuleConfig, Status


class SourceCheck:
    """The pids the modules run in, and the verdict on what claims to come from one."""

    def __init__(self) -> None:
        self.pid_of: dict[str, int] = {}
        self.refused: dict[str, dict[str, int]] = {"heartbeat": {}, "config": {}}  # kind -> module -> n

    def learn(self, name: str, pid: int | None) -> None:
        """`name` runs in process `pid` (supervisord says so); None or 0: not known."""
        if pid:
            self.pid_of[name] = pid
        else:
            self.pid_of.pop(name, None)

    def refuse_heartbeat(self, msg: Status, key_module: str) -> str | None:
        """Why the heartbeat `msg` that came on `key_module`'s key is not believed, or None."""
        return self._refuse("heartbeat", msg.name, msg.pid, key_module)

    def refuse_config(self, msg: ModuleConfig, key_module: str) -> str | None:
        """Why the configuration `msg` that came on `key_module`'s key is not believed, or None."""
        return self._refuse("config", msg.module, msg.pid, key_module)

    def _refuse(self, kind: str, named: str, pid: int, key_module: str) -> str | None:
        reason = None
        if named != key_module:
            reason = f"a {kind} naming {named!r} on {key_module!r}'s key"
        elif named in self.pid_of and pid != self.pid_of[named]:
            reason = f"a {kind} of {named} from pid {pid} ({named} runs as pid {self.pid_of[named]})"
        if reason is not None:
            counts = self.refused[kind]
            counts[key_module] = counts.get(key_module, 0) + 1
        return reason
