"""base_server: velocity commands to the B21's synchro-drive, odometry, bumpers, battery (§2.3.1)."""
