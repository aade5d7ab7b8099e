"""Unit tests of the RPL runtime (src_agent.rpl)."""
