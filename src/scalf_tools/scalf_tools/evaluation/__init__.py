"""Evaluation of recorded runs (no rclpy): `criteria` (the one definition of a fall, a flight
phase and a recovery), `run_data` (a bag's series), `metrics`, `plots` and `analyze` (the
`analyze` tool: metrics.json and PNGs), `checks` and `tables` (scenario checks and their
tables), `results` (docs/results.md), `scenario_plot` and `scenario_video`.
"""
