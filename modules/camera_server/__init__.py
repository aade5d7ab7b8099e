"""camera_server: grabs images from the pan-tilt camera on request (§2.3.1, §3.1.4)."""
