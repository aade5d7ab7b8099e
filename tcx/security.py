"""Zenoh configurations of the authenticated, authorised bus (issue #20; docs/security.md).

Pure functions: nothing here opens a session. `router_config` is a router that listens only on
TLS, requires a client certificate signed by the directory's CA (mutual TLS), optionally a
user name and password from a zenoh user-password dictionary, and applies access control
with `default_permission: "deny"`: what a role may do is the `RULES` table below, the role
being the common name of the certificate the client presented (`cert_common_names`), and
optionally one of the role's user names (`usernames`). `client_config` is a client (client
mode: peers that find each other would talk directly and bypass the router's access control,
zenoh issue #2137) that connects to that endpoint with its role's certificate.

The zenoh 1.x keys used (verified against zenoh 1.10 by tests/bus/test_secure_bus.py):
`listen/endpoints` `["tls/HOST:PORT"]`; `transport/link/protocols` `["tls"]`;
`transport/link/tls/{root_ca_certificate, listen_certificate, listen_private_key,
enable_mtls, connect_certificate, connect_private_key, verify_name_on_connect,
close_link_on_expiration}`; `transport/auth/usrpwd/{dictionary_file, user, password}`;
`access_control/{enabled, default_permission, rules[{id, permission, flows, messages,
key_exprs}], subjects[{id, cert_common_names, usernames}], policies[{id, rules, subjects}]}`.
A client presents its certificate only with `enable_mtls: true` in its own configuration too.

How zenoh decides: a message on a transport is allowed when a policy of one of the subjects the
transport matches allows it and no deny rule of that subject's policies covers it; nothing
matched is denied. A rule matches when its key expression *includes* the message's, so a
deny rule on `rhino/hw/**` stops a put on `rhino/hw/base/cmd` but not one on the wildcard
`rhino/**` (which zenoh delivers to a `rhino/hw/base/cmd` subscriber): docs/security.md,
"What is not protected yet".
"""

from __future__ import annotations

import json
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh

from tcx import keys, topics
from tcx.certs import CA_CERT, CertError, cert_path, check, check_private, key_path
from tcx.config import SHARED_MEMORY

# What a verb lets a role do, as the (flow, message) pairs of zenoh's access control seen from
# the router: ingress is what the client sends, egress what the router hands it. Publishing
# needs to learn of the subscribers (matching status); asking, of the queryables.
VERBS: dict[str, tuple[tuple[str, str], ...]] = {
    "publish": (("ingress", "put"), ("ingress", "delete"), ("egress", "declare_subscriber")),
    "subscribe": (("ingress", "declare_subscriber"), ("egress", "put"), ("egress", "delete")),
    "serve": (("ingress", "declare_queryable"), ("egress", "query"), ("ingress", "reply")),
    "ask": (("ingress", "query"), ("egress", "reply"), ("egress", "declare_queryable")),
    "live": (("ingress", "liveliness_token"),),  # declare its liveliness token
    "watch": (  # see the others' tokens
        ("ingress", "declare_liveliness_subscriber"),
        ("ingress", "liveliness_query"),
        ("egress", "liveliness_token"),
    ),
}
FLOWS = ("ingress", "egress")


@dataclass(frozen=True)
class Rule:
    """One row of the table: `role` may (`allow`) or may not (`deny`, which wins over every
    allow of the role) do `verbs` on `key_exprs`."""

    role: str
    verbs: tuple[str, ...]
    key_exprs: tuple[str, ...]
    permission: str = "allow"

    def __post_init__(self) -> None:
        unknown = [v for v in self.verbs if v not in VERBS]
        if unknown or not self.verbs:
            raise ValueError(f"rule of {self.role}: unknown verbs {unknown} (known: {', '.join(VERBS)})")
        if self.permission not in ("allow", "deny"):
            raise ValueError(f"rule of {self.role}: permission must be allow or deny")
        if not self.key_exprs:
            raise ValueError(f"rule of {self.role}: no key expression")


HW = keys.HW_ALL
BASE = topics.CMD_VEL.key  # the base server's velocity command: colli's (on the robot's host)
TRUTH = keys.WORLD_TRUTH + "/**"  # includes rhino/world/truth itself
ALIVE = keys.ALIVE_CHANNEL + "/**"
# The services the operator console asks (rhino_cli/console: its keys.srv calls) — reading, and
# pausing sim time, which is the operator's to do.
CONSOLE_SERVICES = (
    keys.srv("world", "info"),
    keys.srv("world", "pause"),
    keys.srv("planner", "plan"),
    keys.srv("src_agent", "trace"),
    keys.srv("src_agent", "fluents"),
    keys.srv("src_agent", "tasks"),
)
# The latched topics (their last value is asked for by query); every key is a concrete key or a
# family, none includes a service or an action.
LATCHED = tuple(t.key for t in topics.ALL if t.latched and not t.key.startswith(keys.WORLD_TRUTH))

# The roles: the robot's on-board host owns the hardware; the off-board station runs modules and
# the SRC but never drives the hardware directly; the operator watches (console, rhino bus echo)
# and asks the console's questions, nothing else.
RULES: tuple[Rule, ...] = (
    Rule("robot", ("publish", "subscribe", "serve", "ask"), (keys.ALL,)),
    Rule("robot", ("live", "watch"), (ALIVE,)),
    Rule("station", ("publish", "subscribe", "serve", "ask"), (keys.ALL,)),
    Rule("station", ("live", "watch"), (ALIVE,)),
    Rule("station", ("publish",), (HW, BASE), "deny"),
    Rule("operator", ("subscribe",), (keys.ALL,)),
    Rule("operator", ("ask",), LATCHED + CONSOLE_SERVICES),
    Rule("operator", ("watch",), (ALIVE,)),
    Rule("operator", ("subscribe", "ask"), (TRUTH,), "deny"),
)


def access_control(
    rules: Sequence[Rule] = RULES, usernames: Mapping[str, Sequence[str]] | None = None
) -> dict[str, Any]:
    """zenoh's `access_control` section for `rules`: one subject a role (its certificate's
    common name, and one of `usernames[role]` if given), one policy a role, default deny."""
    roles = list(dict.fromkeys(r.role for r in rules))
    zrules: list[dict[str, Any]] = []
    policies: dict[str, list[str]] = {role: [] for role in roles}
    for i, rule in enumerate(rules):
        for flow in FLOWS:
            messages = list(dict.fromkeys(m for v in rule.verbs for f, m in VERBS[v] if f == flow))
            if not messages:
                continue
            rid = f"{rule.role}-{i}-{rule.permission}-{flow}"
            zrules.append(
                {
                    "id": rid,
                    "permission": rule.permission,
                    "flows": [flow],
                    "messages": messages,
                    "key_exprs": list(rule.key_exprs),
                }
            )
            policies[rule.role].append(rid)
    subjects = []
    for role in roles:
        subject: dict[str, Any] = {"id": role, "cert_common_names": [role]}
        names = (usernames or {}).get(role)
        if names is not None:
            if not names:
                raise CertError(f"role {role}: an empty list of user names would match nobody")
            subject["usernames"] = list(names)
        subjects.append(subject)
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": zrules,
        "subjects": subjects,
        "policies": [{"id": role, "rules": ids, "subjects": [role]} for role, ids in policies.items()],
    }


def router_json5(
    endpoint: str,
    certs_dir: Path | str,
    role: str,
    users_file: Path | str | None = None,
    acl: Sequence[Rule] | None = RULES,
    usernames: Mapping[str, Sequence[str]] | None = None,
    connect: Sequence[str] = (),
) -> str:
    """The router's configuration as JSON5 text (see `router_config`)."""
    for ep in (endpoint, *connect):
        _tls_endpoint(ep)
    where = Path(check(certs_dir, role)).resolve()
    if usernames is not None and users_file is None:
        raise CertError("user names for the roles need a users file")
    cfg: dict[str, Any] = {
        "mode": "router",
        "listen": {"endpoints": [endpoint]},
        "connect": {"endpoints": list(connect)},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {
            "shared_memory": SHARED_MEMORY,
            "link": {
                "protocols": ["tls"],
                "tls": {
                    **_tls(where),
                    "listen_certificate": str(cert_path(where, role)),
                    "listen_private_key": str(key_path(where, role)),
                    # router to router (another host's router): the same certificate
                    "connect_certificate": str(cert_path(where, role)),
                    "connect_private_key": str(key_path(where, role)),
                },
            },
        },
    }
    if users_file is not None:
        users = read_users(Path(users_file))
        for r, names in (usernames or {}).items():
            missing = [n for n in names if n not in users]
            if missing:
                raise CertError(f"user {missing[0]} of role {r} is not in the users file {users_file}")
        path = str(Path(users_file).resolve())
        cfg["transport"]["auth"] = {"usrpwd": {"dictionary_file": path}}
    if acl is not None:
        cfg["access_control"] = access_control(acl, usernames)
    return json.dumps(cfg, indent=2)


def router_config(
    endpoint: str,
    certs_dir: Path | str,
    role: str,
    users_file: Path | str | None = None,
    acl: Sequence[Rule] | None = RULES,
    usernames: Mapping[str, Sequence[str]] | None = None,
    connect: Sequence[str] = (),
) -> zenoh.Config:
    """A router on the TLS `endpoint` (e.g. "tls/127.0.0.1:7447") with `role`'s certificate from
    `certs_dir`: mutual TLS under the directory's CA, user/password authentication against
    `users_file` (zenoh's dictionary, one `user:password` a line, mode 0600) if given, and the
    access control of `acl` (None: none — every authenticated client may do everything);
    `connect`: other routers' TLS endpoints, reached with the same certificate.
    Raises `CertError` (one line) for a missing or unusable certificate, key or users file."""
    return zenoh.Config.from_json5(
        router_json5(endpoint, certs_dir, role, users_file, acl, usernames, connect)
    )


def client_json5(
    endpoint: str,
    certs_dir: Path | str,
    role: str,
    user: str | None = None,
    password: str | None = None,
    wait_s: float = 0.0,
) -> str:
    """The client's configuration as JSON5 text (see `client_config`); `wait_s`: how long its
    session waits for the router to answer before it fails to open (0: it fails at once, zenoh's
    default for clients; a system's programs wait, as they may start with the router)."""
    _tls_endpoint(endpoint)
    where = Path(check(certs_dir, role)).resolve()
    if (user is None) != (password is None):
        raise CertError("user/password authentication needs both a user and a password")
    cfg: dict[str, Any] = {
        "mode": "client",
        # wait up to `wait_s` for the router, trying every 0.1..1 s; then fail to open
        "connect": {
            "endpoints": [endpoint],
            "timeout_ms": int(wait_s * 1000),
            "retry": {"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2.0},
        },
        "listen": {"endpoints": []},
        "scouting": {"multicast": {"enabled": False}},
        "transport": {
            "shared_memory": SHARED_MEMORY,
            "link": {
                "protocols": ["tls"],
                "tls": {
                    **_tls(where),
                    "connect_certificate": str(cert_path(where, role)),
                    "connect_private_key": str(key_path(where, role)),
                },
            },
        },
    }
    if user is not None:
        if not user or ":" in user or not password:
            raise CertError("a user name must be non-empty without ':', a password non-empty")
        cfg["transport"]["auth"] = {"usrpwd": {"user": user, "password": password}}
    return json.dumps(cfg, indent=2)


def client_config(
    endpoint: str,
    certs_dir: Path | str,
    role: str,
    user: str | None = None,
    password: str | None = None,
) -> zenoh.Config:
    """A client (never a peer) of the router at the TLS `endpoint`, presenting `role`'s
    certificate (mutual TLS), checking the router's against the directory's CA and its name
    against the endpoint's host, and, if given, a user name and password."""
    return zenoh.Config.from_json5(client_json5(endpoint, certs_dir, role, user, password))


def read_users(path: Path) -> dict[str, str]:
    """A zenoh user-password dictionary (`user:password` a line): raises `CertError` if the file
    is missing, readable by others, or has a line without a user or a password."""
    check_private(path, "users file")
    users: dict[str, str] = {}
    for n, line in enumerate(path.read_text().splitlines(), 1):
        line = line.strip()
        if not line:
            continue
        user, sep, password = line.partition(":")
        if not sep or not user.strip() or not password.strip():
            raise CertError(f"users file {path}, line {n}: not user:password")
        users[user.strip()] = password.strip()
    if not users:
        raise CertError(f"users file {path} has no user")
    return users


def _tls(where: Path) -> dict[str, Any]:
    return {
        "root_ca_certificate": str(where / CA_CERT),
        "enable_mtls": True,
        "verify_name_on_connect": True,
        "close_link_on_expiration": True,
    }


def _tls_endpoint(endpoint: str) -> None:
    if not re.match(r"^tls/[^/\s]+:\d+$", endpoint):
        raise CertError(f"not a TLS endpoint: {endpoint!r} (tls/HOST:PORT)")
