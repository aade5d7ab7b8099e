"""sonar_server: the ring of 24 sonars (§2.3.1)."""
