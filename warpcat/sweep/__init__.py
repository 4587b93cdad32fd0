"""Parametric sweeps (being written)."""
