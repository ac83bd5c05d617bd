"""Scenario sweeps on a distributed engine (docs/robustness_maps.md)."""
