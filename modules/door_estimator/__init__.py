"""Door state estimation: opening angles from laser scans by template matching (book §2.3.1)."""
