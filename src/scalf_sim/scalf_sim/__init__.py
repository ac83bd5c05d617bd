"""SCalf MuJoCo simulation: MJCF generation (mjcf) and the pure-Python sim core (sim_core)."""
