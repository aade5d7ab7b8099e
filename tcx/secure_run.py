"""The secure bus of one running system (`rhino up --secure`; docs/security.md).

`rhino up --secure` checks the certificates and writes, into the run directory's `zenoh/`
folder (mode 0700, files 0600): the router's configuration (TLS only, mutual TLS under the
deployment's CA, the role table's access control, the users file if the certificate directory
has one), one client configuration per role (client mode, never peer: peers that find each
other bypass the router, zenoh issue #2137) and `roles.json`, which program takes which role.
Every bus session of that system — modules under supervisord, the in-process host, and the
command-line tools a user runs later against the same run directory — then opens with
`session_file(run, mode, name)`: the router's file for the router, else its role's.

A program's role is fixed by the deployment (`roles.json`: the registry's hosts, robot or
station); a name the table does not know — a user's tool, a test — gets `RHINO_ROLE` if set, else
the least-privileged role, `operator`. `RHINO_ROLE` never changes a program's role, so setting it
for one command cannot reach the modules that command starts.
"""

from __future__ import annotations

import json
import os
import re
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import zenoh

from tcx import config

# tcx.certs and tcx.security (cryptography) are imported only where a secure bus is written or
# found broken: every module's bus opens through `session_config`, and on the open bus that
# must not cost the import of a cryptography library in twenty processes starting at once.

FOLDER = "zenoh"  # in the run directory
ROLES_FILE = "roles.json"
ROUTER_FILE = "router.json5"
USERS_FILE = "users"  # in the certificate directory: zenoh's user:password dictionary, one user a role
ROLE_ENV = "RHINO_ROLE"
LEAST = "operator"
CONNECT_S = 10.0  # how long a session waits for the router (it may be starting, or restarting)


def tls_endpoint(endpoint: str) -> str:
    """The TLS endpoint on the host and port of a router endpoint (`tcp/127.0.0.1:7447` →
    `tls/127.0.0.1:7447`)."""
    m = re.match(r"^(?:tcp|tls)/([^/\s]+:\d+)$", endpoint)
    if not m:
        from tcx import certs

        raise certs.CertError(f"not a router endpoint: {endpoint!r} (tcp/HOST:PORT)")
    return f"tls/{m.group(1)}"


def write(run: Path, certs_dir: Path, endpoint: str, roles: Mapping[str, str]) -> Path:
    """Check the certificates of every role in `roles` and write the system's secure bus files
    into `run`; raises `CertError` (one line) before writing anything if a certificate, key or
    the users file is missing or unusable. Returns the folder."""
    from tcx import certs, security

    tls = tls_endpoint(endpoint)
    needed = sorted({*roles.values(), LEAST})
    unknown = [r for r in needed if r not in certs.ROLES]
    if unknown:
        raise certs.CertError(f"no such role {unknown[0]!r} (roles: {', '.join(certs.ROLES)})")
    for role in needed:
        certs.check(certs_dir, role)
    users_file = certs_dir / USERS_FILE
    users = security.read_users(users_file) if users_file.exists() else None
    if users is not None:
        missing = [r for r in needed if r not in users]
        if missing:
            raise certs.CertError(f"users file {users_file}: no user {missing[0]!r} (one user a role)")
    host_role = roles.get("router", "robot")
    texts = {
        ROUTER_FILE: security.router_json5(
            tls,
            certs_dir,
            host_role,
            users_file=users_file if users else None,
            usernames={r: [r] for r in certs.ROLES if r in users} if users else None,
        )
    }
    for role in needed:
        user, password = (role, users[role]) if users else (None, None)
        texts[f"{role}.json5"] = security.client_json5(tls, certs_dir, role, user, password, CONNECT_S)
    texts[ROLES_FILE] = json.dumps({"endpoint": tls, "programs": dict(roles)}, indent=1)
    folder = run / FOLDER
    clear(run)
    run.mkdir(mode=0o700, parents=True, exist_ok=True)
    folder.mkdir(mode=0o700)
    for name, text in texts.items():
        fd = os.open(folder / name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as f:
            f.write(text)
    return folder


def clear(run: Path) -> None:
    """Remove a secure bus's files: the system in `run` starts on the open bus."""
    shutil.rmtree(run / FOLDER, ignore_errors=True)


def endpoint(run: Path) -> str | None:
    """The secure router's endpoint of the system in `run`, or None if it runs on the open bus."""
    table = _table(run)
    return None if table is None else str(table["endpoint"])


def role_of(run: Path, name: str) -> str | None:
    """The role a session named `name` takes in the system in `run` (None: the open bus)."""
    table = _table(run)
    if table is None:
        return None
    programs: dict[str, str] = table["programs"]
    if name in programs:
        return programs[name]
    return os.environ.get(ROLE_ENV) or LEAST


def session_file(run: Path, mode: str, name: str | None) -> Path | None:
    """The zenoh configuration file a session of `mode` ("router" or "peer") named `name` opens
    with in the system in `run`; None if that system runs on the open bus."""
    if mode == "router":
        path = run / FOLDER / ROUTER_FILE
        return path if path.exists() else None
    role = role_of(run, name or "")
    if role is None:
        return None
    path = run / FOLDER / f"{role}.json5"
    if not path.exists():
        from tcx import certs

        raise certs.CertError(f"no bus configuration for role {role!r} in {path.parent}")
    return path


def session_config(mode: str, name: str | None) -> zenoh.Config:
    """The configuration a bus session of `mode` named `name` opens with: an explicit
    `RHINO_ZENOH_CONFIG` (peers), else the secure bus of the system in the run directory if it
    has one, else the open bus (`tcx.config.session_config`)."""
    explicit = mode == "peer" and os.environ.get("RHINO_ZENOH_CONFIG")
    path = None if explicit else session_file(config.run_dir(), mode, name)
    return zenoh.Config.from_file(str(path)) if path is not None else config.session_config(mode)


def _table(run: Path) -> dict[str, Any] | None:
    path = run / FOLDER / ROLES_FILE
    try:
        table = json.loads(path.read_text())
    except FileNotFoundError:
        return None
    except (OSError, ValueError) as exc:
        from tcx import certs

        raise certs.CertError(f"{path}: unreadable ({exc})") from None
    if not isinstance(table, dict) or not isinstance(table.get("programs"), dict):
        from tcx import certs

        raise certs.CertError(f"{path}: not a roles table")
    return table
