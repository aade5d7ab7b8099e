"""mail_stub: the local SMTP server of the A-wing; stores mail in per-person Maildirs."""
