"""Conversations by mail (book §3.1.2, §6.4.1): jobs from readings, the calendar of mail times,
the bus channel."""
