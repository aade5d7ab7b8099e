"""mail_stub: the A-wing's SMTP server (aiosmtpd) storing mail in per-person Maildirs."""

from modules.mail_stub.node import MailStub
from tcx.module import run_module

run_module(MailStub)
