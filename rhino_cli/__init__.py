"""The `rhino` command line: launch, inspect and drive the system (DESIGN.md §7)."""
