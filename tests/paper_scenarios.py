"""The paper scenarios of the suite and the checks each must report (one list for the
in-process run of all of them and the runs over ROS)."""

from __future__ import annotations

CHECKS: dict[str, set[str]] = {
    "pendulum_impact": {"min_impact_vy", "max_recovery_time", "gait_at", "no_fall"},
    "transitions": {"gait_sequence", "min_flight_phases", "max_flight_phases:trot",
                    "min_mean_vx", "no_fall"},
    "top_speed_trot": {"min_mean_vx", "no_fall"},
    "top_speed_flying_trot": {"min_mean_vx", "min_flight_phases", "no_fall"},
    "rough_trot": {"min_mean_vx", "gait_at", "max_abs_roll_deg", "no_fall"},
    "rough_flying_trot": {"min_mean_vx", "gait_at", "min_flight_phases", "no_fall"},
}

# Run over ROS as well, whole: the gait requests through every gait and back, with flight
# phases. The pendulum's stimulus, a ROS interface of its own (/sim/release_pendulum), runs
# over ROS in a short run of its own (tests/integration/test_scenarios.py). The others differ
# over ROS only in their numbers, which the in-process run checks and the ROS-vs-in-process
# identity tests tie to the graph; scripts/results.sh runs every one of them over ROS for
# docs/results.md.
OVER_ROS = ("transitions",)
