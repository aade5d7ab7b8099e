"""laser_server: the B21's two 180-degree lasers merged into one scan in the robot frame (§2.3.1)."""
