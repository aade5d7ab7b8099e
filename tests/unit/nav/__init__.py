"""Unit tests of the navigation and state-estimation algorithms (no processes, no bus)."""
