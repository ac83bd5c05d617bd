"""Flight timing of eq. 1 of the SCalf-III paper (§2.2.1, appendix A1-A2). No rclpy.

The stance, swing and flight (vacant) times of a diagonal-pair gait from its step
frequency f and the torso heights H_p, H_to, and the inverse for the heights.
"""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Timing:
    """Flight timing of eq. 1. Times [s]; vertical torso velocities [m/s], z up."""

    t_sky: float    # flight (vacant) time, no foot on the ground
    t_stand: float  # stance time of one diagonal pair
    t_swing: float  # swing time of one diagonal pair, = 1/f - t_stand
    v_to: float     # torso vertical velocity at take-off, >= 0 (upward)
    v_td: float     # torso vertical velocity at touch-down, <= 0 (downward)


def flight_timing(f: float, H_p: float, H_to: float, g: float = 9.81) -> Timing:
    """Eq. 1 with signs derived in REP-103 (z up), g > 0 the magnitude of gravity.

    Heights are torso heights above its touch-down height (appendix A1-A2): the torso leaves
    the ground at H_to, rises ballistically to the peak H_p and falls H_p to touch-down.
    Rise t_1 = sqrt(2 (H_p - H_to) / g), fall t_2 = sqrt(2 H_p / g), t_sky = t_1 + t_2;
    v_to = +sqrt(2 g (H_p - H_to)) (upward), v_td = v_to - g t_sky = -sqrt(2 g H_p)
    (downward). t_stand = 1/(2f) - t_sky, t_swing = 1/(2f) + t_sky. The paper's eq. 1 uses
    g = -9.8 and prints v_to with the wrong sign for z up; this form is the physical one.
    Trot: H_p = H_to = 0 gives t_sky = 0, t_stand = t_swing = 1/(2f).

    Raises ValueError if an input is out of range or the flight does not fit in the cycle.
    """
    for name, v in (("f", f), ("H_p", H_p), ("H_to", H_to), ("g", g)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ValueError(f"flight_timing: {name} must be a finite number, got {v!r}")
    if f <= 0.0:
        raise ValueError(f"flight_timing: step frequency f must be > 0 Hz, got {f}")
    if g <= 0.0:
        raise ValueError(f"flight_timing: g is the magnitude of gravity and must be > 0, "
                         f"got {g}")
    if H_to < 0.0:
        raise ValueError(f"flight_timing: take-off height H_to must be >= 0 m, got {H_to}")
    if H_p < H_to:
        raise ValueError(f"flight_timing: peak height H_p = {H_p} m must be >= take-off "
                         f"height H_to = {H_to} m (Table 1)")
    rise = math.sqrt(2.0 * (H_p - H_to) / g)
    fall = math.sqrt(2.0 * H_p / g)
    t_sky = rise + fall
    half = 0.5 / f
    t_stand = half - t_sky
    if t_stand <= 0.0:
        raise ValueError(f"flight_timing: the flight does not fit in the cycle: t_sky = "
                         f"{t_sky:.4f} s >= 1/(2f) = {half:.4f} s (f = {f} Hz, H_p = {H_p} "
                         f"m, H_to = {H_to} m); lower H_p or f")
    return Timing(t_sky=t_sky, t_stand=t_stand, t_swing=half + t_sky,
                  v_to=g * rise, v_td=0.0 - g * fall)


def heights_from_velocities(v_to: float, v_td: float, g: float = 9.81) -> tuple[float, float]:
    """Inverse of eq. 1 for the heights: (H_p, H_to) from v_to >= 0 and v_td <= 0."""
    H_p = v_td * v_td / (2.0 * g)
    return H_p, max(0.0, H_p - v_to * v_to / (2.0 * g))


__all__ = ["Timing", "flight_timing", "heights_from_velocities"]
