"""mail_stub: the local SMTP server of the A-wing; stores mail in per-person Maildirs.

The Maildir format and the port/root conventions are in `maildrop`; what is the stub's own is
its bus key, here so that the email server can subscribe without importing aiosmtpd.
"""

from tcx import keys

DELIVERED = keys.data("mail_stub", "delivered")
