"""pantilt_server: points the camera (pan, tilt) (§2.3.1)."""
