"""Plan adaptors of the courier: requests (P-1), the scheduler (P-2), assumption monitor (P-3),
CLOSED-DOOR-TACTICS and the opportunity mechanism (book §3.4, §6.1.2)."""
