"""Rhino's functional-layer modules: one package per module (algorithm + process wrapper)."""
