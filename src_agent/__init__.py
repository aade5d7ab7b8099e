"""Structured Reactive Controller: plan language runtime, plans, adaptors, projection."""
