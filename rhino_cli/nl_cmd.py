"""`rhino nl parse TEXT`: the language server's interpretation of a mail body, without a bus.

Runs the very classes the nl_server runs (`Interpreter`), with the map loaded from maps/.
"""

from __future__ import annotations

import argparse
import json
import sys


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    n = sub.add_parser("nl", help="natural-language interpretation of mail (in-process)")
    nsub = n.add_subparsers(dest="nl_command", required=True, metavar="VERB")
    p = nsub.add_parser("parse", help="speech act, parse and resolution of TEXT as a mail body")
    p.add_argument("text")
    p.add_argument(
        "--from",
        dest="sender",
        default="anonymous@a-wing.local",
        help="the sender's address ('me', 'my desk')",
    )
    p.add_argument("--subject", default="")
    p.add_argument("--date", default="", help="the mail's date (RFC 2822 or ISO); default: now")
    p.add_argument("--map", default="a-wing")
    p.add_argument("--json", action="store_true")
    p.set_defaults(handler=run)


def run(args: argparse.Namespace) -> int:
    from email.utils import formatdate

    from maps.satd import MapError, SatdMap
    from modules.nl_server.interpreter import Interpreter, Mail

    try:
        satd = SatdMap.load(args.map)
    except MapError as exc:
        print(f"rhino nl parse: {exc}", file=sys.stderr)
        return 2
    sender = args.sender if "@" in args.sender else f"{args.sender}@{satd.mail_domain}"
    mail = Mail(sender, args.subject, args.text, args.date or formatdate(localtime=True))
    result = Interpreter(satd.objects()).interpret(mail)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2, ensure_ascii=False))
        return 0
    res = result.resolution
    print(result.speech_act.to_term().pretty())
    print()
    print(result.parse.term.pretty() if result.parse.term else "(no parse)")
    print()
    print(f"{res.status}" + (f": {res.reason}" if res.reason else ""))
    for i, reading in enumerate(res.readings, 1):
        refs = ", ".join(f"{k}={v}" for k, v in reading.refs.items())
        print(f"  {i}. {reading.text}" + (f"  [{refs}]" if refs else ""))
        for key in ("deadline", "start", "end", "at"):
            if key in reading.times:
                print(f"     {key}: {reading.times[key]}")
    return 0
