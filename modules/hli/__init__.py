"""hli: the watchdog over all modules: restarts crashed or hung ones and reconnects them (§2.3.1)."""
