"""`rhino mail send | inbox`: mail to the robot and the robot's mail to people, via the SMTP stub.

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
    m.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    return send(args) if args.mail_command == "send" else inbox(args.address, args.json)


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
