"""`tcx.security`: the secure router's and clients' zenoh configurations, without a session
(tests/bus/test_secure_bus.py opens real ones)."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest

from tcx import certs, security
from tcx.certs import CertError

EP = "tls/127.0.0.1:7447"


@pytest.fixture()
def pki(tmp_path: Path) -> Path:
    where = tmp_path / "certs"
    certs.init_certs(where)
    return where


def test_the_router_listens_on_tls_only_with_mutual_tls_and_denies_by_default(pki: Path) -> None:
    cfg = json.loads(security.router_json5(EP, pki, "robot"))
    assert cfg["mode"] == "router" and cfg["listen"]["endpoints"] == [EP]
    assert cfg["transport"]["link"]["protocols"] == ["tls"]
    tls = cfg["transport"]["link"]["tls"]
    assert tls["enable_mtls"] is True and tls["root_ca_certificate"] == str(pki.resolve() / "ca.pem")
    assert tls["listen_certificate"] == tls["connect_certificate"] == str(pki.resolve() / "robot.pem")
    assert tls["listen_private_key"] == tls["connect_private_key"] == str(pki.resolve() / "robot.key")
    acl = cfg["access_control"]
    assert acl["enabled"] is True and acl["default_permission"] == "deny"
    assert acl["subjects"] == [{"id": r, "cert_common_names": [r]} for r in ("robot", "station", "operator")]
    assert "auth" not in cfg["transport"] and cfg["connect"]["endpoints"] == []
    other = "tls/127.0.0.2:7447"  # another host's router, reached with the same certificate
    linked = json.loads(security.router_json5(EP, pki, "robot", connect=[other]))
    assert linked["connect"]["endpoints"] == [other]
    router = security.router_config(EP, pki, "robot")  # zenoh takes it
    assert json.loads(router.get_json("access_control/default_permission")) == "deny"


def _allowed(acl: dict, role: str, flow: str, message: str, permission: str = "allow") -> set[str]:
    """The key expressions on which `role` has a rule of `permission` for `message` in `flow`."""
    policy = next(p for p in acl["policies"] if p["subjects"] == [role])
    rules = [r for r in acl["rules"] if r["id"] in policy["rules"] and r["permission"] == permission]
    return {k for r in rules if flow in r["flows"] and message in r["messages"] for k in r["key_exprs"]}


def test_the_role_table_becomes_rules_by_flow_and_message() -> None:
    acl = security.access_control()
    assert _allowed(acl, "robot", "ingress", "put") == {"rhino/**"}
    assert _allowed(acl, "station", "ingress", "put") == {"rhino/**"}
    assert _allowed(acl, "station", "ingress", "put", "deny") == {"rhino/hw/**", "rhino/base_server/cmd_vel"}
    assert _allowed(acl, "operator", "ingress", "put") == set()  # the operator publishes nothing
    assert _allowed(acl, "operator", "ingress", "declare_subscriber") == {"rhino/**"}
    assert _allowed(acl, "operator", "egress", "put", "deny") == {"rhino/world/truth/**"}
    asked = _allowed(acl, "operator", "ingress", "query")
    assert set(security.CONSOLE_SERVICES) <= asked and "rhino/localization/pose" in asked
    assert not any("/srv/" in k for k in asked - set(security.CONSOLE_SERVICES))
    assert "rhino/**" not in asked and not any(k.startswith("rhino/world/truth") for k in asked)
    assert _allowed(acl, "operator", "ingress", "liveliness_token") == set()
    assert _allowed(acl, "robot", "ingress", "liveliness_token") == {"rhino/alive/**"}
    ids = [r["id"] for r in acl["rules"]]
    assert len(ids) == len(set(ids))


def test_the_consoles_services_are_the_ones_its_code_asks() -> None:
    console = Path(__file__).resolve().parents[3] / "rhino_cli" / "console"
    text = "".join(p.read_text() for p in console.glob("*.py"))
    for key in security.CONSOLE_SERVICES:
        module, _srv, name = key.split("/")[1:]
        assert f'"{name}"' in text and (f'"{module}"' in text or module == "src_agent"), key


def test_usernames_narrow_a_roles_subject_and_must_be_in_the_users_file(pki: Path, tmp_path: Path) -> None:
    users = certs.write_users(tmp_path / "users", {"alice": "pw1", "robot-host": "pw2"})
    assert oct(users.stat().st_mode & 0o777) == "0o600"
    cfg = json.loads(security.router_json5(EP, pki, "robot", users, usernames={"operator": ["alice"]}))
    assert cfg["transport"]["auth"]["usrpwd"] == {"dictionary_file": str(users.resolve())}
    operator = next(s for s in cfg["access_control"]["subjects"] if s["id"] == "operator")
    assert operator == {"id": "operator", "cert_common_names": ["operator"], "usernames": ["alice"]}
    with pytest.raises(CertError, match="user bob of role operator is not in the users file"):
        security.router_json5(EP, pki, "robot", users, usernames={"operator": ["bob"]})
    with pytest.raises(CertError, match="need a users file"):
        security.router_json5(EP, pki, "robot", usernames={"operator": ["alice"]})


def test_a_users_file_others_can_read_or_a_bad_one_is_refused_in_one_line(pki: Path, tmp_path: Path) -> None:
    users = certs.write_users(tmp_path / "users", {"alice": "pw"})
    os.chmod(users, 0o644)
    with pytest.raises(CertError, match=r"users file .* is readable by others \(mode 0644\)"):
        security.router_config(EP, pki, "robot", users_file=users)
    with pytest.raises(CertError, match="users file .* is missing"):
        security.router_config(EP, pki, "robot", users_file=tmp_path / "nobody")
    bad = tmp_path / "bad"
    bad.write_text("alice\n")
    os.chmod(bad, 0o600)
    with pytest.raises(CertError, match="line 1: not user:password"):
        security.router_config(EP, pki, "robot", users_file=bad)


def test_the_client_is_a_client_with_its_roles_certificate(pki: Path) -> None:
    cfg = json.loads(security.client_json5(EP, pki, "operator", user="alice", password="pw"))
    assert (
        cfg["mode"] == "client" and cfg["connect"]["endpoints"] == [EP] and cfg["listen"]["endpoints"] == []
    )
    tls = cfg["transport"]["link"]["tls"]
    assert tls["connect_certificate"] == str(pki.resolve() / "operator.pem")
    assert tls["enable_mtls"] is True and tls["verify_name_on_connect"] is True  # it shows its certificate
    assert cfg["transport"]["auth"]["usrpwd"] == {"user": "alice", "password": "pw"}
    assert "auth" not in json.loads(security.client_json5(EP, pki, "robot"))["transport"]
    security.client_config(EP, pki, "station")  # zenoh takes it


def test_configurations_are_refused_in_one_line_for_what_would_fail_later(pki: Path) -> None:
    with pytest.raises(CertError, match="not a TLS endpoint"):
        security.router_config("tcp/127.0.0.1:7447", pki, "robot")
    with pytest.raises(CertError, match="needs both a user and a password"):
        security.client_config(EP, pki, "robot", user="alice")
    os.chmod(pki / "station.key", 0o640)
    with pytest.raises(CertError, match="station.key is readable by others"):
        security.client_config(EP, pki, "station")
    with pytest.raises(CertError, match="bad role name"):
        security.client_config(EP, pki, "../robot")
    with pytest.raises(ValueError, match="unknown verbs"):
        security.Rule("robot", ("drive",), ("rhino/**",))
