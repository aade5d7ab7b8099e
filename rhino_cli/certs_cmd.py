"""`rhino certs init | rotate | show`: the CA and the roles' certificates of the secure bus.

The certificates live in `RHINO_DATA_DIR/certs` (default ./data/certs; `--dir` elsewhere):
`ca.pem`/`ca.key`, and `<role>.pem`/`<role>.key` for robot, station and operator
(`tcx.certs`; docs/security.md). `init` refuses to replace an existing CA without `--force`;
`rotate` re-issues role certificates under the same CA; `show` lists every certificate with
its validity and what is wrong with it. Errors are one line on stderr, exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys


def _days(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a whole number: {text!r}") from None
    if not 1 <= value <= 36500:
        raise argparse.ArgumentTypeError("must be in 1..36500")
    return value


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    c = sub.add_parser("certs", help="certificates of the secure bus (TLS, mTLS): a CA and one per role")
    what = c.add_subparsers(dest="certs_command", metavar="VERB", required=True)
    directory = {"metavar": "DIR", "help": "the certificate directory (default: data/certs)"}
    i = what.add_parser("init", help="create the CA and the robot, station and operator certificates")
    i.add_argument("--dir", **directory)
    i.add_argument("--days", type=_days, default=365, help="validity of the role certificates (365)")
    i.add_argument("--force", action="store_true", help="replace an existing CA (and every certificate)")
    i.set_defaults(handler=init)
    r = what.add_parser("rotate", help="re-issue role certificates under the same CA (new keys)")
    r.add_argument("--dir", **directory)
    r.add_argument("--role", help="only this role (default: every role with a certificate)")
    r.add_argument("--days", type=_days, default=365, help="validity of the new certificates (365)")
    r.set_defaults(handler=rotate)
    s = what.add_parser("show", help="every certificate: subject, issuer, validity, problems")
    s.add_argument("--dir", **directory)
    s.add_argument("--json", action="store_true", help="print a JSON list instead")
    s.set_defaults(handler=show)


def _fail(verb: str, exc: Exception) -> int:
    print(f"rhino certs {verb}: {exc}", file=sys.stderr)
    return 2


def init(args: argparse.Namespace) -> int:
    from tcx import certs

    try:
        written = certs.init_certs(args.dir, days=args.days, force=args.force)
    except (certs.CertError, OSError) as exc:
        return _fail("init", exc)
    print(f"a new CA and {len(certs.ROLES)} role certificates in {written[0].parent}:")
    for path in written:
        print(f"  {path.name}")
    print("copy ca.pem and a host's <role>.pem/.key to that host; keep ca.key here (rotate needs it)")
    return 0


def rotate(args: argparse.Namespace) -> int:
    from tcx import certs

    try:
        written = certs.rotate(args.dir, role=args.role, days=args.days)
    except (certs.CertError, OSError) as exc:
        return _fail("rotate", exc)
    roles = sorted({p.stem for p in written})
    print(f"re-issued {', '.join(roles)} for {args.days} days in {written[0].parent}")
    return 0


def show(args: argparse.Namespace) -> int:
    from tcx import certs

    try:
        infos = certs.inspect(args.dir)
    except (certs.CertError, OSError) as exc:
        return _fail("show", exc)
    if args.json:
        print(json.dumps([info.to_dict() for info in infos], indent=2))
        return 0
    if not infos:
        print("no certificates (rhino certs init)")
        return 0
    for info in infos:
        status = "ok" if info.problem is None else info.problem
        if info.is_ca:
            signed = "self-signed CA"
        else:
            signed = "signed by the CA" if info.signed_by_ca else "NOT signed by the CA"
        until = f"until {info.not_after} ({info.days_left:g} days)"
        print(f"{info.file:14} CN={info.subject:10} {signed:20} {until}  {status}")
    return 0
