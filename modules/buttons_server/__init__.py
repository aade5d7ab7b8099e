"""buttons_server: the four coloured buttons with lights: blink, wait for a press (§3.2.4)."""
