"""mail_stub: the local SMTP server of the A-wing; stores mail in per-person Maildirs.

The Maildir format and the port/root conventions are in `maildrop`; its bus topic (the hint
that a mail was stored) is `tcx.topics.MAIL_DELIVERED`.
"""
