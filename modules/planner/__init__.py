"""Path planner: value-iteration navigation functions over the A-wing occupancy grid (book §2.3.1, §5.1)."""
