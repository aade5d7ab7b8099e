"""recorder: the bus recorded to MCAP for replay, reports and the Foxglove app."""
