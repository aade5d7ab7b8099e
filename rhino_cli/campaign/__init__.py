"""Campaigns: many isolated `rhino run`s (or projections) on dask.distributed (`rhino batch`)."""
