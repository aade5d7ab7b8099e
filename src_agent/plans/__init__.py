"""The courier's plan library: low-level and high-level plans as data (book §3.2, §3.3, §6.1.1)."""
