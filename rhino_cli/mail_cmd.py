"""`rhino mail send | inbox | refused`: mail to the robot and the robot's mail to people, via the
SMTP stub, and the mail the robot refused to take as a job (with the reason).

Composing, sending and reading Maildirs is `maildrop`'s, the same code the stub and the email
server use; this is only the command line around it.
"""

from __future__ import annotations

import argparse
import json
import sys

from maildrop import DOMAIN


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    m = sub.add_parser("mail", help="mail to and from the robot through the SMTP stub")
    msub = m.add_subparsers(dest="mail_command", required=True, metavar="VERB")
    s = msub.add_parser("send", help="send a mail (to the robot by default)")
    s.add_argument(
        "--from", dest="sender", required=True, help=f"sender: an address in {DOMAIN} or a person's name"
    )
    s.add_argument("--subject", default="")
    s.add_argument("--to", default="rhino", help="recipient (default: rhino)")
    s.add_argument("--in-reply-to", default="", help="Message-ID of the mail this answers")
    s.add_argument("body")
    i = msub.add_parser("inbox", help="the mail in ADDR's mailbox (what the robot sent them)")
    i.add_argument("address", help=f"an address in {DOMAIN} or a person's name")
    i.add_argument("--json", action="store_true")
    r = msub.add_parser(
        "refused", help="the mail the robot refused as a job (unknown or forged sender), with why"
    )
    r.add_argument(
        "address", nargs="?", default="rhino", help="the robot's address or mailbox (default: rhino)"
    )
    r.add_argument("--json", action="store_true")
    m.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    if args.mail_command == "send":
        return send(args)
    if args.mail_command == "refused":
        return refused(args.address, args.json)
    return inbox(args.address, args.json)


def send(args: argparse.Namespace) -> int:
    from maildrop import SendError, compose
    from maildrop import send as smtp_send

    try:
        msg = compose(args.sender, args.to, args.subject, args.body, args.in_reply_to, DOMAIN)
    except ValueError as exc:
        print(f"rhino mail send: {exc}", file=sys.stderr)
        return 2
    try:
        smtp_send(msg)
    except SendError as exc:
        hint = " (is `rhino up` running?)" if "not reachable" in str(exc) else ""
        print(f"rhino mail send: {exc}{hint}", file=sys.stderr)
        return 1
    print(f"sent to {msg['To']}", file=sys.stderr)
    print(msg["Message-ID"])
    return 0


def inbox(address: str, as_json: bool) -> int:
    from maildrop import (
        Maildir,
        MaildirError,
        address_of,
        delivery_order,
        delivery_time,
        mail_root,
        person_of,
    )
    from modules.email_server.decode import decode_mail

    try:
        box = Maildir(mail_root(), person_of(address_of(address), DOMAIN), create=False)
    except MaildirError as exc:
        print(f"rhino mail inbox: {exc}", file=sys.stderr)
        return 2
    mails = []
    if box.exists:
        seen = set(box.cur_ids())
        for msg_id in sorted(box.new_ids() + box.cur_ids(), key=delivery_order):
            mail = decode_mail(box.read(msg_id), msg_id, delivery_time(msg_id))
            mails.append({**mail, "seen": msg_id in seen})
    if as_json:
        print(json.dumps(mails, indent=2, ensure_ascii=False))
        return 0
    if not mails:
        print(f"no mail for {box.person}", file=sys.stderr)
    for m in mails:
        print(f"{m['date']}  from {m['sender']}  {'(read) ' if m['seen'] else ''}{m['subject']}")
        for line in m["body"].splitlines() or [""]:
            print(f"    {line}")
    return 0


def refused(address: str, as_json: bool) -> int:
    from maildrop import (
        Maildir,
        MaildirError,
        address_of,
        delivery_order,
        delivery_time,
        mail_root,
        person_of,
    )
    from modules.email_server.decode import decode_mail, header_of
    from modules.email_server.inbox import REASON_HEADER, refused_folder

    try:
        box = refused_folder(
            Maildir(mail_root(), person_of(address_of(address), DOMAIN), create=False), create=False
        )
    except MaildirError as exc:
        print(f"rhino mail refused: {exc}", file=sys.stderr)
        return 2
    mails = []
    if box.exists:
        for msg_id in sorted(box.cur_ids() + box.new_ids(), key=delivery_order):
            raw = box.read(msg_id)
            mail = decode_mail(raw, msg_id, delivery_time(msg_id))
            envelope = header_of(raw, "Return-Path")
            mails.append({**mail, "envelope": envelope, "reason": header_of(raw, REASON_HEADER)})
    if as_json:
        print(json.dumps(mails, indent=2, ensure_ascii=False))
        return 0
    if not mails:
        print(f"no refused mail for {box.person}", file=sys.stderr)
    for m in mails:
        sender, envelope = m["sender"] or "(none)", m["envelope"] or "(none)"
        print(f"{m['date']}  from {sender}  envelope {envelope}  {m['subject']}")
        print(f"    refused: {m['reason']}")
    return 0
