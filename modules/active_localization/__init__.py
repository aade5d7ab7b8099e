"""Active localization: relative moves that minimise the expected uncertainty of the pose
(book §3.1.1, §6.4.4)."""
