"""maildrop: the A-wing's mail conventions in one place, for everyone who touches the mail.

The SMTP stub writes Maildirs, the email server reads and acknowledges them, and `rhino mail`
lists them and sends mail. They must agree on the on-disk layout, on which addresses name
which mailbox, and on how a mail is composed; so that is one implementation here, not three
that drift apart (a permission or address fix made in one process missed by the others), and
not code the CLI borrows from inside other processes' modules. The parts: the Maildir format
and the address → mailbox rule (`maildir`), composing and sending a message (`outgoing`), and
the domain, host, port and mail-root conventions (`config`).

Plain Python on purpose: no bus, nothing of `modules/`, `src_agent/` or `rhino_cli/`, so a
CLI command or a test can read mail without starting anything.
"""

from maildrop.config import DEFAULT_PORT, DOMAIN, HOST, mail_root, smtp_port
from maildrop.maildir import (
    INFO_SEEN,
    INFO_TRASHED,
    Maildir,
    MaildirError,
    delivery_order,
    delivery_time,
    make_root,
    person_of,
)
from maildrop.outgoing import MAX_BODY, SendError, address_of, compose, send

__all__ = [
    "DEFAULT_PORT",
    "DOMAIN",
    "HOST",
    "INFO_SEEN",
    "INFO_TRASHED",
    "MAX_BODY",
    "Maildir",
    "MaildirError",
    "SendError",
    "address_of",
    "compose",
    "delivery_order",
    "delivery_time",
    "mail_root",
    "make_root",
    "person_of",
    "send",
    "smtp_port",
]
