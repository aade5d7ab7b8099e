"""The secure bus files of a run directory (`tcx.secure_run`, written by `rhino up --secure`):
what each session opens with, and the one-line refusals before anything starts."""

from __future__ import annotations

import datetime as dt
import json
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from tcx import certs, secure_run
from tcx.certs import CertError
from tests.unit.tcx.test_certs import _forge

ROOT = Path(__file__).resolve().parents[3]
ROLES = {"router": "robot", "colli": "robot", "src_agent": "station", "rhino-run": "station"}


@pytest.fixture()
def pki(tmp_path: Path) -> Path:
    where = tmp_path / "certs"
    certs.init_certs(where)
    return where


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def test_the_files_are_private_and_every_session_opens_with_its_role(
    pki: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    run = tmp_path / "run"
    folder = secure_run.write(run, pki, "tcp/127.0.0.1:7447", ROLES)
    assert _mode(folder) == 0o700
    assert sorted(p.name for p in folder.iterdir()) == [
        "operator.json5",
        "robot.json5",
        "roles.json",
        "router.json5",
        "station.json5",
    ]
    assert all(_mode(p) == 0o600 for p in folder.iterdir())
    router = json.loads((folder / "router.json5").read_text())
    assert router["mode"] == "router" and router["listen"]["endpoints"] == ["tls/127.0.0.1:7447"]
    assert router["access_control"]["default_permission"] == "deny"
    assert router["transport"]["auth"]["usrpwd"]["dictionary_file"] == str(pki / "users")
    station = json.loads((folder / "station.json5").read_text())
    assert station["mode"] == "client" and station["connect"]["endpoints"] == ["tls/127.0.0.1:7447"]
    assert station["transport"]["auth"]["usrpwd"]["user"] == "station"
    assert station["connect"]["timeout_ms"] == secure_run.CONNECT_S * 1000  # it waits for its router
    assert secure_run.endpoint(run) == "tls/127.0.0.1:7447"
    assert secure_run.session_file(run, "router", "router") == folder / "router.json5"
    assert secure_run.session_file(run, "peer", "colli") == folder / "robot.json5"
    assert secure_run.session_file(run, "peer", "src_agent") == folder / "station.json5"
    assert secure_run.session_file(run, "peer", "rhino-status") == folder / "operator.json5"  # the least
    monkeypatch.setenv("RHINO_ROLE", "station")
    assert secure_run.role_of(run, "rhino-bus") == "station"  # a tool's user may hold another role ...
    assert secure_run.role_of(run, "colli") == "robot"  # ... which never reaches a program
    secure_run.clear(run)
    assert secure_run.endpoint(run) is None and secure_run.session_file(run, "peer", "colli") is None


def test_an_unusable_certificate_or_users_file_is_one_line_and_writes_nothing(
    pki: Path, tmp_path: Path
) -> None:
    run = tmp_path / "run"

    def refused() -> str:
        with pytest.raises(CertError) as exc:
            secure_run.write(run, pki, "tcp/127.0.0.1:7447", ROLES)
        assert "\n" not in str(exc.value) and not run.exists()
        return str(exc.value)

    now = dt.datetime.now(dt.UTC)
    _forge(pki, "station", now - dt.timedelta(days=10), now - dt.timedelta(days=1))
    assert "station.pem expired on" in refused()
    certs.rotate(pki, role="station")
    (pki / "users").chmod(0o644)
    assert "readable by others" in refused()
    certs.write_users(pki / "users", {"robot": "a", "station": "b"})
    assert refused().endswith("no user 'operator' (one user a role)")
    (pki / "users").write_text("robot\n")
    (pki / "users").chmod(0o600)
    assert "not user:password" in refused()
    (pki / "operator.key").unlink()
    (pki / "users").unlink()
    assert "operator.key is missing" in refused()
    with pytest.raises(CertError, match="not a router endpoint"):
        secure_run.write(run, pki, "udp/127.0.0.1:1", ROLES)


def test_rhino_up_secure_without_certificates_says_so_in_one_line_and_starts_nothing(tmp_path: Path) -> None:
    env = {
        "RHINO_RUN_DIR": str(tmp_path / "run"),
        "RHINO_DATA_DIR": str(tmp_path / "data"),
        "PATH": "/usr/bin:/bin",
    }
    res = subprocess.run(
        [sys.executable, "-m", "rhino_cli.main", "up", "--secure"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert res.returncode == 2 and res.stdout == ""
    certs_dir = tmp_path / "data" / "certs"
    assert res.stderr == f"rhino up --secure: no certificates in {certs_dir}: run `rhino certs init` first\n"
    assert not (tmp_path / "run").exists()
