"""Position estimation: Monte Carlo localization with accuracy and ambiguity percepts
(book §2.3.1, §3.1.1)."""
