"""A client of supervisord's XML-RPC interface over its unix socket (used by the HLI and the CLI)."""

from __future__ import annotations

import http.client
import xmlrpc.client
from pathlib import Path
from typing import Any

from supervisor.xmlrpc import SupervisorTransport


class SupervisorDown(RuntimeError):
    """supervisord is not running (no socket, or it does not answer)."""


class Supervisor:
    def __init__(self, run_dir: Path) -> None:
        self.socket = run_dir / "supervisor.sock"
        self._connect()

    def _connect(self) -> None:
        transport = SupervisorTransport(None, None, serverurl=f"unix://{self.socket}")
        self.proxy = xmlrpc.client.ServerProxy("http://127.0.0.1", transport=transport)

    def call(self, method: str, *args: Any) -> Any:
        if not self.socket.exists():
            raise SupervisorDown(
                f"supervisord is not running (no socket {self.socket.name} in the run directory)"
            )
        try:
            return getattr(self.proxy.supervisor, method)(*args)
        except xmlrpc.client.Fault as fault:
            if "SHUTDOWN_STATE" in fault.faultString:
                raise SupervisorDown("supervisord is shutting down") from None
            raise
        except (OSError, xmlrpc.client.ProtocolError, http.client.HTTPException) as exc:
            # a request cut off half-way leaves the connection unusable ("Request-sent"): start afresh
            self._connect()
            raise SupervisorDown(f"supervisord does not answer: {exc}") from None

    def running(self) -> bool:
        return self.state() == "RUNNING"

    def state(self) -> str | None:
        """supervisord's state (RUNNING, SHUTDOWN, ...), or None when it does not answer."""
        try:
            return str(self.call("getState")["statename"])
        except SupervisorDown as exc:
            return "SHUTDOWN" if "shutting down" in str(exc) else None
        except xmlrpc.client.Fault:
            return None

    def processes(self) -> list[dict[str, Any]]:
        return list(self.call("getAllProcessInfo"))

    def process(self, name: str) -> dict[str, Any]:
        return dict(self.call("getProcessInfo", name))

    def start(self, name: str, wait: bool = True) -> bool:
        return bool(self.call("startProcess", name, wait))

    def stop(self, name: str, wait: bool = True) -> bool:
        return bool(self.call("stopProcess", name, wait))

    def shutdown(self) -> None:
        self.call("shutdown")
