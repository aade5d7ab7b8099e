"""Reactive collision avoidance: the dynamic window approach following the planner's policy
(book §2.3.1, §3.2.1)."""
