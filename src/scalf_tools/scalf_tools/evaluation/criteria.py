"""The one definition of a fall, a flight phase and a recovery (no rclpy).

The bag metrics (`scalf_tools.evaluation.metrics`: falls, flight_phases), their plots and the
scenario checks (`scalf_tools.evaluation.checks`: no_fall, min/max_flight_phases,
max_recovery_time) all use these; docs/recording.md and docs/scenarios.md describe them.

- Fall: torso z < FALL_HEIGHT (odom frame: height above flat ground at z = 0) or |roll| or
  |pitch| > FALL_ANGLE_DEG. A fall is one interval of consecutive such samples.
- Flight phase: all four /foot_contacts normal forces (force.z) below FLIGHT_THRESHOLD; a
  phase of n samples lasts n * dt (dt: the median sample period, whole nanoseconds).
- Recovery after a disturbance: `recovery` (roll and lateral-speed bands around the
  pre-disturbance means).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

FALL_HEIGHT = 0.45      # [m] torso below this: fallen (issue 8)
FALL_ANGLE_DEG = 45.0   # [deg] |roll| or |pitch| beyond this: fallen
FLIGHT_THRESHOLD = 1.0  # [N] all four normal forces below this: flight. Sim contact forces
#                         are exactly 0 in the air (the flying-trot test of
#                         tests/unit/test_gaits_inprocess.py uses it); raise it for noisy
#                         force sensors.


def intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(first, last)] index ranges of the runs of True in a boolean array."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return []
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def sample_period(t: np.ndarray) -> float:
    """Median sample period [s], rounded to whole nanoseconds."""
    if len(t) < 2:
        return 0.0
    return round(float(np.median(np.diff(t))) * 1e9) * 1e-9


# ---------------------------------------------------------------------------- fall
def fall_criteria(height: float = FALL_HEIGHT, angle_deg: float = FALL_ANGLE_DEG) -> str:
    """The fall criteria as text (metrics.json's `criteria`)."""
    return (f"torso z < {height:g} m (odom frame) or |roll| or |pitch| > {angle_deg:g} deg")


def fall_events(t: np.ndarray, z: np.ndarray, rpy: np.ndarray, height: float = FALL_HEIGHT,
                angle_deg: float = FALL_ANGLE_DEG) -> list[dict[str, Any]]:
    """The falls of a torso trajectory (t [s], z [m], rpy [rad]): one dict per interval
    with its start, end, reason, lowest height and largest |roll|, |pitch| [deg]."""
    deg = np.degrees(rpy)
    low = z < height
    tilt = (np.abs(deg[:, 0]) > angle_deg) | (np.abs(deg[:, 1]) > angle_deg)
    events = []
    for a, b in intervals(low | tilt):
        reasons = []
        if low[a:b + 1].any():
            reasons.append(f"height < {height:g} m")
        if tilt[a:b + 1].any():
            reasons.append(f"|roll| or |pitch| > {angle_deg:g} deg")
        events.append({"t_start": float(t[a]), "t_end": float(t[b]),
                       "reason": " and ".join(reasons),
                       "min_height_m": float(z[a:b + 1].min()),
                       "max_abs_roll_deg": float(np.abs(deg[a:b + 1, 0]).max()),
                       "max_abs_pitch_deg": float(np.abs(deg[a:b + 1, 1]).max())})
    return events


# ---------------------------------------------------------------------------- flight
def flight_mask(fz: np.ndarray, threshold: float = FLIGHT_THRESHOLD) -> np.ndarray:
    """True where all four normal forces are below `threshold`."""
    return np.all(np.asarray(fz) < threshold, axis=1)


def flight_phases(t: np.ndarray, fz: np.ndarray, threshold: float = FLIGHT_THRESHOLD
                  ) -> list[tuple[float, float]]:
    """(start [s], duration [s]) of the flight phases: all four normal forces below
    threshold; a phase of n samples lasts n * the median sample period."""
    if len(t) == 0:
        return []
    dt = sample_period(t)
    return [(float(t[a]), float((b - a + 1) * dt))
            for a, b in intervals(flight_mask(fz, threshold))]


# ---------------------------------------------------------------------------- recovery
def recovery(s: Any, t_trigger: float, roll_band: float, vy_band: float,
             pre_window: float, t_end: float | None = None) -> dict[str, Any]:
    """Recovery after a disturbance at t_trigger (see docs/scenarios.md).

    `s`: a run series with t [s], rpy (N, 3) [rad] and v_yaw (N, 3) (vx, vy [m/s] in the
    yaw-aligned frame), e.g. `scalf_tools.evaluation.checks.RunSeries`.
    Reference: mean roll and yaw-frame vy over [t_trigger - pre_window, t_trigger]. The robot
    is disturbed where |roll - ref| > roll_band [rad] or |vy - ref| > vy_band [m/s]. Impact:
    the first disturbed sample after t_trigger. Recovered: the sample after the last
    disturbed one before t_end; recovery time = recovered - impact. Returns a dict with
    impact_s, recovered_s, recovery_time_s (None if it never settles before t_end, and None
    if it never left the bands: then no impact was seen, and a recovery time of 0 would
    pass a disturbance that missed the robot), the peak roll deviation [deg] and peak vy
    deviation [m/s].
    """
    t = s.t
    t_end = float(t[-1]) if t_end is None else t_end
    pre = (t >= t_trigger - pre_window) & (t < t_trigger)
    if not pre.any():
        return {"reason": "no samples before the trigger"}
    roll, vy = s.rpy[:, 0], s.v_yaw[:, 1]
    r0, v0 = float(roll[pre].mean()), float(vy[pre].mean())
    post = (t >= t_trigger) & (t <= t_end)
    dr, dv = np.abs(roll - r0), np.abs(vy - v0)
    bad = ((dr > roll_band) | (dv > vy_band)) & post
    res: dict[str, Any] = {"trigger_s": t_trigger, "roll_ref_deg": math.degrees(r0),
                           "vy_ref_mps": v0,
                           "peak_roll_deviation_deg": float(np.degrees(dr[post].max()))
                           if post.any() else None,
                           "peak_vy_deviation_mps": float(dv[post].max()) if post.any() else None}
    idx = np.flatnonzero(bad)
    if len(idx) == 0:
        res.update(impact_s=None, recovered_s=None, recovery_time_s=None,
                   reason="no impact seen: roll and lateral speed never left the bands "
                          "after the trigger")
        return res
    last = int(idx[-1])
    res["impact_s"] = float(t[idx[0]])
    if last + 1 >= len(t) or t[last + 1] > t_end or t_end - t[last] < 0.5:
        res.update(recovered_s=None, recovery_time_s=None,
                   reason=f"still outside the bands within 0.5 s of the window end "
                          f"{t_end:g} s")
        return res
    res["recovered_s"] = float(t[last + 1])
    res["recovery_time_s"] = float(t[last + 1] - t[idx[0]])
    return res
