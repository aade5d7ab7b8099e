"""Certificates for the authenticated bus (issue #20): a CA and one key + certificate per role.

`init_certs` makes, in `RHINO_DATA_DIR/certs` (mode 0700) unless told otherwise, a self-signed
CA (`ca.pem`, `ca.key`) and for each role (`robot`, `station`, `operator`) `<role>.key` and
`<role>.pem`: the role as the subject's common name — what zenoh's access control matches with
`cert_common_names` — and the subject alternative names that TLS name verification needs on
loopback (localhost, 127.0.0.1 and the 127.0.0.2 / 127.0.0.3 a two-host setup on one machine
uses, ::1). A role's certificate serves both ends of a link (server and client authentication):
a router listens with it and a client presents it for mutual TLS. Keys are ECDSA P-256 in
PKCS#8 PEM (what zenoh's rustls reads), written 0600; every file is written to a temporary file
and renamed, so a reader never sees half a key. An existing CA is never overwritten unless
`force`: every certificate it signed would stop working.

`rotate` re-issues role certificates (new key, fresh validity, the same SANs) under the same
CA; `inspect` describes every certificate of the directory; `check` raises `CertError` with a
one-line reason for what would make a TLS session fail or leak: a missing file, an expired or
not yet valid certificate, one the directory's CA did not sign, a key that is not the
certificate's, a key file others can read.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
import os
import re
import secrets
import stat
import tempfile
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from tcx.config import data_dir

ROLES = ("robot", "station", "operator")
HOSTS = ("localhost", "127.0.0.1", "127.0.0.2", "127.0.0.3", "::1")
DAYS = 365
CA_NAME = "Rhino SRC CA"
CA_CERT = "ca.pem"
USERS = "users"  # zenoh's user:password dictionary of the roles (`rhino certs init`)
CA_KEY = "ca.key"
CA_DAYS = 3650  # the CA outlives many rotations of the role certificates
SKEW = dt.timedelta(minutes=5)  # certificates are valid from a little before now: clocks differ
KEY_MODE = 0o600
DIR_MODE = 0o700
CERT_MODE = 0o644
_ROLE = re.compile(r"^[a-z][a-z0-9_-]{0,62}$")


class CertError(Exception):
    """A certificate directory that cannot serve a TLS session; the message is one line."""


@dataclass(frozen=True)
class CertInfo:
    """One certificate file of a directory, as `inspect` and `rhino certs show` describe it."""

    file: str
    subject: str  # the subject's common name: the role (or the CA's name)
    issuer: str
    not_before: str  # ISO 8601, UTC
    not_after: str
    days_left: float
    signed_by_ca: bool  # signed by the directory's ca.pem (the CA: self-signed)
    is_ca: bool
    hosts: tuple[str, ...]  # subject alternative names
    problem: str | None  # what `check` says of this role (None: usable)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["hosts"] = list(self.hosts)
        return data


def default_dir() -> Path:
    """`RHINO_DATA_DIR/certs` (RHINO_DATA_DIR defaults to the project's ./data)."""
    return data_dir() / "certs"


def cert_path(directory: Path, role: str) -> Path:
    return directory / f"{_role(role)}.pem"


def key_path(directory: Path, role: str) -> Path:
    return directory / f"{_role(role)}.key"


def init_certs(
    directory: Path | str | None = None,
    roles: Sequence[str] = ROLES,
    days: int = DAYS,
    hosts: Sequence[str] = HOSTS,
    force: bool = False,
) -> list[Path]:
    """Create the CA and each role's key and certificate; returns the files written."""
    where = _directory(directory, create=True)
    roles = [_role(r) for r in roles]
    if not roles:
        raise CertError("no role to issue a certificate for")
    _check_days(days)
    sans = _sans(hosts)
    if not force and ((where / CA_CERT).exists() or (where / CA_KEY).exists()):
        raise CertError(f"{where / CA_CERT} exists: a new CA would invalidate every certificate (--force)")
    now = _now()
    ca_key = ec.generate_private_key(ec.SECP256R1())
    name = x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, CA_NAME)])
    ca = (
        x509.CertificateBuilder()
        .subject_name(name)
        .issuer_name(name)
        .public_key(ca_key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - SKEW)
        .not_valid_after(now + dt.timedelta(days=max(CA_DAYS, days)))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(_usage(ca=True), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(ca_key.public_key()), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    written = [_write_key(where / CA_KEY, ca_key), _write_cert(where / CA_CERT, ca)]
    for role in roles:
        written += _issue(where, role, ca, ca_key, days, sans, now)
    # a second factor beside the certificate: one user a role, named as the role, a random password
    written.append(write_users(where / USERS, {role: secrets.token_urlsafe(24) for role in roles}))
    return written


def rotate(
    directory: Path | str | None = None,
    role: str | None = None,
    days: int = DAYS,
    hosts: Sequence[str] | None = None,
) -> list[Path]:
    """Re-issue role certificates under the same CA with a fresh validity and a new key: `role`
    (issued even if it had none), else every role that has a certificate. A certificate keeps
    its subject alternative names unless `hosts` is given."""
    where = _directory(directory, create=False)
    _check_days(days)
    ca, ca_key = _load_ca(where)
    now = _now()
    if ca.not_valid_after_utc <= now:
        raise CertError(f"the CA {where / CA_CERT} expired on {_iso(ca.not_valid_after_utc)} (init --force)")
    roles = [_role(role)] if role is not None else _roles_in(where)
    if not roles:
        raise CertError(f"no role certificate in {where} to rotate")
    written: list[Path] = []
    for r in roles:
        if hosts is not None:
            sans = _sans(hosts)
        else:
            try:
                old = _load_cert(cert_path(where, r))
                sans = list(old.extensions.get_extension_for_class(x509.SubjectAlternativeName).value)
            except (CertError, x509.ExtensionNotFound):
                sans = _sans(HOSTS)
        written += _issue(where, r, ca, ca_key, days, sans, now)
    return written


def inspect(directory: Path | str | None = None) -> list[CertInfo]:
    """Every certificate (`*.pem`) of the directory, the CA first; `problem` is what `check`
    says of that role (of the CA itself for ca.pem)."""
    where = _directory(directory, create=False)
    ca: x509.Certificate | None
    try:
        ca = _load_cert(where / CA_CERT)
    except CertError:
        ca = None
    now = _now()
    infos = []
    files = sorted(where.glob("*.pem"), key=lambda p: (p.name != CA_CERT, p.name))
    for path in files:
        try:
            cert = _load_cert(path)
        except CertError as exc:
            infos.append(CertInfo(path.name, "", "", "", "", 0.0, False, False, (), str(exc)))
            continue
        is_ca = path.name == CA_CERT
        try:
            if is_ca:
                _check_ca(where)
            else:
                check(where, path.stem)
            problem = None
        except CertError as exc:
            problem = str(exc)
        infos.append(
            CertInfo(
                file=path.name,
                subject=_cn(cert.subject),
                issuer=_cn(cert.issuer),
                not_before=_iso(cert.not_valid_before_utc),
                not_after=_iso(cert.not_valid_after_utc),
                days_left=round((cert.not_valid_after_utc - now).total_seconds() / 86400, 1),
                signed_by_ca=ca is not None and _signed_by(cert, ca),
                is_ca=is_ca,
                hosts=_hosts(cert),
                problem=problem,
            )
        )
    return infos


def check(directory: Path | str | None, role: str) -> Path:
    """Raise `CertError` unless `role`'s key and certificate in `directory` can open a TLS
    session under the directory's CA; returns the directory."""
    where = _directory(directory, create=False)
    ca = _check_ca(where)
    cert_file, key_file = cert_path(where, role), key_path(where, role)
    cert = _load_cert(cert_file)
    _check_validity(cert_file, cert)
    if not _signed_by(cert, ca):
        raise CertError(f"{cert_file} is not signed by the CA {where / CA_CERT}")
    key = _load_key(key_file)
    if key.public_key() != cert.public_key():
        raise CertError(f"{key_file} is not the key of {cert_file}")
    return where


def write_users(path: Path | str, users: Mapping[str, str]) -> Path:
    """Write a zenoh user-password dictionary (`user:password` a line), mode 0600, atomically."""
    lines = []
    for user, password in users.items():
        if not user or ":" in user or not password or any(c in user + password for c in "\r\n"):
            raise CertError(f"bad user {user!r} or password for a users file")
        lines.append(f"{user}:{password}\n")
    if not lines:
        raise CertError("a users file needs at least one user")
    return _write_atomic(Path(path), "".join(lines).encode(), KEY_MODE)


def check_private(path: Path, what: str = "file") -> None:
    """Raise `CertError` unless `path` exists and only its owner can read or write it (a key, a
    password file)."""
    try:
        mode = stat.S_IMODE(path.stat().st_mode)
    except FileNotFoundError:
        raise CertError(f"{what} {path} is missing") from None
    except OSError as exc:
        raise CertError(f"{what} {path}: {exc.strerror}") from None
    if mode & 0o077:
        raise CertError(f"{what} {path} is readable by others (mode {mode:04o}): chmod 600 {path}")


# ---------------------------------------------------------------------------------------------------


def _now() -> dt.datetime:
    return dt.datetime.now(dt.UTC).replace(microsecond=0)


def _iso(t: dt.datetime) -> str:
    return t.astimezone(dt.UTC).isoformat().replace("+00:00", "Z")


def _role(role: str) -> str:
    if not isinstance(role, str) or not _ROLE.match(role) or role == "ca":
        raise CertError(f"bad role name {role!r}: lower-case letters, digits, - and _ (not 'ca')")
    return role


def _check_days(days: int) -> None:
    if not isinstance(days, int) or isinstance(days, bool) or not 1 <= days <= 36500:
        raise CertError(f"days must be a whole number from 1 to 36500, got {days!r}")


def _directory(directory: Path | str | None, create: bool) -> Path:
    where = Path(directory) if directory is not None else default_dir()
    if create:
        where.mkdir(mode=DIR_MODE, parents=True, exist_ok=True)
        os.chmod(where, DIR_MODE)  # mkdir's mode is masked by the umask, an existing one is kept
    elif not where.is_dir():
        raise CertError(f"no certificate directory {where} (rhino certs init)")
    return where


def _sans(hosts: Iterable[str]) -> list[x509.GeneralName]:
    sans: list[x509.GeneralName] = []
    for host in hosts:
        try:
            sans.append(x509.IPAddress(ipaddress.ip_address(host)))
        except ValueError:
            if not re.match(r"^[A-Za-z0-9*]([A-Za-z0-9.-]*[A-Za-z0-9])?$", host):
                raise CertError(f"bad host name {host!r} for a certificate") from None
            sans.append(x509.DNSName(host))
    if not sans:
        raise CertError("a certificate needs at least one host name or address")
    return sans


def _hosts(cert: x509.Certificate) -> tuple[str, ...]:
    try:
        san = cert.extensions.get_extension_for_class(x509.SubjectAlternativeName).value
    except x509.ExtensionNotFound:
        return ()
    return tuple(str(name.value) for name in san if isinstance(name, x509.DNSName | x509.IPAddress))


def _usage(ca: bool) -> x509.KeyUsage:
    return x509.KeyUsage(
        digital_signature=not ca,
        content_commitment=False,
        key_encipherment=False,
        data_encipherment=False,
        key_agreement=False,
        key_cert_sign=ca,
        crl_sign=ca,
        encipher_only=False,
        decipher_only=False,
    )


def _issue(
    where: Path,
    role: str,
    ca: x509.Certificate,
    ca_key: ec.EllipticCurvePrivateKey,
    days: int,
    sans: Sequence[x509.GeneralName],
    now: dt.datetime,
) -> list[Path]:
    key = ec.generate_private_key(ec.SECP256R1())
    not_after = min(now + dt.timedelta(days=days), ca.not_valid_after_utc)
    cert = (
        x509.CertificateBuilder()
        .subject_name(x509.Name([x509.NameAttribute(NameOID.COMMON_NAME, role)]))
        .issuer_name(ca.subject)
        .public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - SKEW)
        .not_valid_after(not_after)
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(_usage(ca=False), critical=True)
        .add_extension(
            x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
            critical=False,
        )
        .add_extension(x509.SubjectAlternativeName(list(sans)), critical=False)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .add_extension(
            x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False
        )
        .sign(ca_key, hashes.SHA256())
    )
    return [_write_key(key_path(where, role), key), _write_cert(cert_path(where, role), cert)]


def _write_key(path: Path, key: ec.EllipticCurvePrivateKey) -> Path:
    pem = key.private_bytes(
        serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8, serialization.NoEncryption()
    )
    return _write_atomic(path, pem, KEY_MODE)


def _write_cert(path: Path, cert: x509.Certificate) -> Path:
    return _write_atomic(path, cert.public_bytes(serialization.Encoding.PEM), CERT_MODE)


def _write_atomic(path: Path, data: bytes, mode: int) -> Path:
    """Write `data` to a temporary file of `path`'s directory with `mode` from its creation on
    (a key is never readable by others, not even for a moment), then rename it over `path`."""
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        os.fchmod(fd, mode)
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def _load_cert(path: Path) -> x509.Certificate:
    try:
        return x509.load_pem_x509_certificate(path.read_bytes())
    except FileNotFoundError:
        raise CertError(f"certificate {path} is missing (rhino certs init)") from None
    except OSError as exc:
        raise CertError(f"certificate {path}: {exc.strerror}") from None
    except ValueError:
        raise CertError(f"{path} is not a PEM certificate") from None


def _load_key(path: Path) -> ec.EllipticCurvePrivateKey:
    if not path.exists():
        raise CertError(f"key {path} is missing")
    check_private(path, "key")
    try:
        key = serialization.load_pem_private_key(path.read_bytes(), password=None)
    except (ValueError, TypeError):
        raise CertError(f"{path} is not an unencrypted PEM private key") from None
    if not isinstance(key, ec.EllipticCurvePrivateKey):
        raise CertError(f"{path} is not an ECDSA key")
    return key


def _load_ca(where: Path) -> tuple[x509.Certificate, ec.EllipticCurvePrivateKey]:
    ca = _load_cert(where / CA_CERT)
    key = _load_key(where / CA_KEY)
    if key.public_key() != ca.public_key():
        raise CertError(f"{where / CA_KEY} is not the key of {where / CA_CERT}")
    return ca, key


def _check_ca(where: Path) -> x509.Certificate:
    ca = _load_cert(where / CA_CERT)
    _check_validity(where / CA_CERT, ca)
    try:
        constraints = ca.extensions.get_extension_for_class(x509.BasicConstraints).value
    except x509.ExtensionNotFound:
        constraints = None
    if constraints is None or not constraints.ca or not _signed_by(ca, ca):
        raise CertError(f"{where / CA_CERT} is not a self-signed CA certificate")
    return ca


def _check_validity(path: Path, cert: x509.Certificate) -> None:
    now = _now()
    if cert.not_valid_after_utc <= now:
        raise CertError(
            f"certificate {path} expired on {_iso(cert.not_valid_after_utc)} (rhino certs rotate)"
        )
    if cert.not_valid_before_utc > now:
        raise CertError(f"certificate {path} is not valid before {_iso(cert.not_valid_before_utc)}")


def _signed_by(cert: x509.Certificate, ca: x509.Certificate) -> bool:
    try:
        cert.verify_directly_issued_by(ca)
    except (ValueError, TypeError, InvalidSignature):
        return False
    return True


def _cn(name: x509.Name) -> str:
    values = name.get_attributes_for_oid(NameOID.COMMON_NAME)
    value = values[0].value if values else ""
    return value if isinstance(value, str) else value.decode(errors="replace")


def _roles_in(where: Path) -> list[str]:
    return sorted(p.stem for p in where.glob("*.pem") if p.name != CA_CERT and _ROLE.match(p.stem))
