"""map_server: the SATD map: symbolic queries, regions, occupancy grids (§2.2)."""
