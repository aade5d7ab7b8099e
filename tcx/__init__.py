"""tcx: Rhino's message-passing layer, rebuilt over Eclipse Zenoh with msgpack payloads.

Named after the TCX library Rhino's modules used. It gives every process one `Bus` (a zenoh
session), typed and versioned message schemas, key names in one place, request/reply and
actions, latched state for late joiners, the shared `Clock`, and the `Module` base class.
"""
