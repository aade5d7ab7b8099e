"""`tcx.certs`: the CA and the roles' certificates of the secure bus, and `rhino certs`."""

from __future__ import annotations

import datetime as dt
import ipaddress
import json
import os
import shutil
import stat
from pathlib import Path

import pytest
from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from rhino_cli.main import main
from tcx import certs, security
from tcx.certs import CertError


def _mode(path: Path) -> int:
    return stat.S_IMODE(path.stat().st_mode)


def _cert(path: Path) -> x509.Certificate:
    return x509.load_pem_x509_certificate(path.read_bytes())


def _cn(name: x509.Name) -> str:
    return str(name.get_attributes_for_oid(NameOID.COMMON_NAME)[0].value)


@pytest.fixture()
def ca_dir(tmp_path: Path) -> Path:
    where = tmp_path / "certs"
    certs.init_certs(where, days=30)
    return where


def test_init_writes_a_ca_and_a_key_and_certificate_per_role_with_private_modes(tmp_path: Path) -> None:
    where = tmp_path / "data" / "certs"
    written = certs.init_certs(where)
    names = {p.name for p in written}
    roles = {f"{r}.{ext}" for r in certs.ROLES for ext in ("pem", "key")}
    assert names == {"ca.pem", "ca.key", "users"} | roles
    assert sorted(p.name for p in where.iterdir()) == sorted(names)  # no temporary file left behind
    assert _mode(where) == 0o700
    for path in written:
        assert _mode(path) == (0o644 if path.suffix == ".pem" else 0o600), path
    users = security.read_users(where / "users")  # a user a role, each its own password
    assert sorted(users) == sorted(certs.ROLES) and len(set(users.values())) == len(certs.ROLES)


def test_init_tightens_an_existing_directory(tmp_path: Path) -> None:
    where = tmp_path / "certs"
    where.mkdir(mode=0o755)
    os.chmod(where, 0o755)
    certs.init_certs(where, roles=("robot",))
    assert _mode(where) == 0o700


def test_role_certificates_name_the_role_are_signed_by_the_ca_and_cover_loopback(ca_dir: Path) -> None:
    ca = _cert(ca_dir / "ca.pem")
    assert ca.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    ca.verify_directly_issued_by(ca)  # self-signed
    for role in certs.ROLES:
        cert = _cert(ca_dir / f"{role}.pem")
        assert _cn(cert.subject) == role and cert.issuer == ca.subject
        cert.verify_directly_issued_by(ca)
        assert not cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        assert san.get_values_for_type(x509.DNSName) == ["localhost"]
        ips = set(san.get_values_for_type(x509.IPAddress))
        assert {ipaddress.ip_address(f"127.0.0.{i}") for i in (1, 2, 3)} <= ips
        usage = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
        assert {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH} <= set(usage)
        key = serialization.load_pem_private_key((ca_dir / f"{role}.key").read_bytes(), None)
        assert key.public_key() == cert.public_key()
        left = cert.not_valid_after_utc - dt.datetime.now(dt.UTC)
        assert dt.timedelta(days=29) < left <= dt.timedelta(days=30)
        assert certs.check(ca_dir, role) == ca_dir


def test_init_refuses_to_replace_a_ca_unless_forced(ca_dir: Path) -> None:
    before = (ca_dir / "ca.pem").read_bytes()
    with pytest.raises(CertError, match="exists: a new CA would invalidate every certificate"):
        certs.init_certs(ca_dir)
    assert (ca_dir / "ca.pem").read_bytes() == before
    certs.init_certs(ca_dir, force=True)
    assert (ca_dir / "ca.pem").read_bytes() != before
    certs.check(ca_dir, "robot")


def test_default_directory_is_the_data_directorys(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RHINO_DATA_DIR", str(tmp_path))
    assert certs.default_dir() == tmp_path.resolve() / "certs"
    certs.init_certs(roles=("operator",))
    certs.check(None, "operator")


def test_rotate_keeps_the_ca_and_gives_a_fresh_validity_and_key(ca_dir: Path) -> None:
    ca_before = (ca_dir / "ca.pem").read_bytes()
    old = {r: _cert(ca_dir / f"{r}.pem") for r in certs.ROLES}
    old_key = (ca_dir / "robot.key").read_bytes()
    written = certs.rotate(ca_dir, days=400)
    assert {p.name for p in written} == {f"{r}.{e}" for r in certs.ROLES for e in ("pem", "key")}
    assert (ca_dir / "ca.pem").read_bytes() == ca_before
    for role in certs.ROLES:
        new = _cert(ca_dir / f"{role}.pem")
        assert new.not_valid_after_utc - old[role].not_valid_after_utc > dt.timedelta(days=369)
        assert new.serial_number != old[role].serial_number
        assert new.extensions.get_extension_for_class(x509.SubjectAlternativeName).value == (
            old[role].extensions.get_extension_for_class(x509.SubjectAlternativeName).value
        )
        certs.check(ca_dir, role)
    assert (ca_dir / "robot.key").read_bytes() != old_key and _mode(ca_dir / "robot.key") == 0o600


def test_rotate_one_role_leaves_the_others(ca_dir: Path) -> None:
    station = (ca_dir / "station.pem").read_bytes()
    assert {p.name for p in certs.rotate(ca_dir, role="robot")} == {"robot.pem", "robot.key"}
    assert (ca_dir / "station.pem").read_bytes() == station


def test_rotate_needs_the_ca_key(ca_dir: Path) -> None:
    (ca_dir / "ca.key").unlink()
    with pytest.raises(CertError, match=r"key .*ca\.key is missing"):
        certs.rotate(ca_dir)


def _forge(where: Path, role: str, not_before: dt.datetime, not_after: dt.datetime) -> None:
    """Re-issue `role`'s certificate under the directory's CA with the given validity."""
    ca = _cert(where / "ca.pem")
    ca_key = serialization.load_pem_private_key((where / "ca.key").read_bytes(), None)
    key = serialization.load_pem_private_key((where / f"{role}.key").read_bytes(), None)
    assert isinstance(ca_key, ec.EllipticCurvePrivateKey) and isinstance(key, ec.EllipticCurvePrivateKey)
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, role)]))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(not_before)
        .not_valid_after(not_after)
        .sign(ca_key, hashes.SHA256())
    )
    (where / f"{role}.pem").write_bytes(cert.public_bytes(serialization.Encoding.PEM))


def _one_line_error(where: Path, role: str) -> str:
    with pytest.raises(CertError) as exc:
        certs.check(where, role)
    message = str(exc.value)
    assert message and "\n" not in message
    return message


def test_check_names_a_missing_file(ca_dir: Path) -> None:
    (ca_dir / "robot.key").unlink()
    assert _one_line_error(ca_dir, "robot") == f"key {ca_dir / 'robot.key'} is missing"
    (ca_dir / "station.pem").unlink()
    assert "station.pem is missing" in _one_line_error(ca_dir, "station")
    (ca_dir / "ca.pem").unlink()
    assert "ca.pem is missing" in _one_line_error(ca_dir, "operator")
    assert "no certificate directory" in _one_line_error(ca_dir / "nowhere", "robot")


def test_check_refuses_an_expired_or_not_yet_valid_certificate(ca_dir: Path) -> None:
    now = dt.datetime.now(dt.UTC)
    _forge(ca_dir, "robot", now - dt.timedelta(days=10), now - dt.timedelta(days=1))
    assert "robot.pem expired on" in _one_line_error(ca_dir, "robot")
    _forge(ca_dir, "robot", now + dt.timedelta(days=1), now + dt.timedelta(days=10))
    assert "robot.pem is not valid before" in _one_line_error(ca_dir, "robot")


def test_check_refuses_a_certificate_of_another_ca(ca_dir: Path, tmp_path: Path) -> None:
    other = tmp_path / "other"
    certs.init_certs(other, roles=("robot",))
    shutil.copy2(other / "robot.pem", ca_dir / "robot.pem")
    shutil.copy2(other / "robot.key", ca_dir / "robot.key")  # its own key: only the signature is wrong
    message = _one_line_error(ca_dir, "robot")
    assert message == f"{ca_dir / 'robot.pem'} is not signed by the CA {ca_dir / 'ca.pem'}"


def test_check_refuses_a_key_that_is_not_the_certificates(ca_dir: Path) -> None:
    shutil.copy2(ca_dir / "station.key", ca_dir / "robot.key")
    assert (
        _one_line_error(ca_dir, "robot") == f"{ca_dir / 'robot.key'} is not the key of {ca_dir / 'robot.pem'}"
    )


def test_check_refuses_a_key_others_can_read(ca_dir: Path) -> None:
    os.chmod(ca_dir / "robot.key", 0o644)
    message = _one_line_error(ca_dir, "robot")
    assert message.startswith(f"key {ca_dir / 'robot.key'} is readable by others (mode 0644)")


def test_inspect_describes_every_certificate_and_its_problem(ca_dir: Path) -> None:
    os.chmod(ca_dir / "operator.key", 0o640)
    infos = {i.file: i for i in certs.inspect(ca_dir)}
    assert list(infos)[0] == "ca.pem" and set(infos) == {"ca.pem", "operator.pem", "robot.pem", "station.pem"}
    ca, robot, operator = infos["ca.pem"], infos["robot.pem"], infos["operator.pem"]
    assert ca.is_ca and ca.signed_by_ca and ca.problem is None and ca.subject == ca.issuer == certs.CA_NAME
    assert (robot.subject, robot.issuer, robot.signed_by_ca) == ("robot", certs.CA_NAME, True)
    assert robot.problem is None
    assert 29 < robot.days_left <= 30 and "127.0.0.2" in robot.hosts
    assert robot.not_before < robot.not_after and robot.not_after.endswith("Z")
    assert operator.problem is not None and "readable by others" in operator.problem


def test_bad_role_names_are_refused(tmp_path: Path) -> None:
    for role in ("../etc", "ca", "Robot", ""):
        with pytest.raises(CertError, match="bad role name"):
            certs.init_certs(tmp_path / "c", roles=(role,))


def test_rhino_certs_commands(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    where = str(tmp_path / "certs")
    assert main(["certs", "init", "--dir", where, "--days", "10"]) == 0
    assert "robot.key" in capsys.readouterr().out
    assert main(["certs", "init", "--dir", where]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith("rhino certs init: ") and err.count("\n") == 1 and "--force" in err
    assert main(["certs", "rotate", "--dir", where, "--role", "robot", "--days", "100"]) == 0
    assert "re-issued robot for 100 days" in capsys.readouterr().out
    assert main(["certs", "show", "--dir", where, "--json"]) == 0
    shown = {i["file"]: i for i in json.loads(capsys.readouterr().out)}
    assert shown["robot.pem"]["days_left"] > 99 and shown["station.pem"]["days_left"] < 11
    assert all(i["problem"] is None for i in shown.values())
    assert main(["certs", "show", "--dir", where]) == 0
    assert "CN=robot" in capsys.readouterr().out
    assert main(["certs", "show", "--dir", str(tmp_path / "nowhere")]) == 2
    assert capsys.readouterr().err.startswith("rhino certs show: no certificate directory")
