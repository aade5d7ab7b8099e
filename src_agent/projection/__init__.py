"""Projection: the courier's plans on a virtual clock against causal models (book ch. 4)."""
