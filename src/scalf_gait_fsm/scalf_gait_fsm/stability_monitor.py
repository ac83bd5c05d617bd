"""Stability and steady-state checks of the gait FSM: the transition conditions of the
SCalf-III paper §2.3.4 (terrain inclination psi_limp, attitude theta_limp / theta_limr,
velocity v_lim; §3.3 values). No rclpy.

StabilityMonitor keeps the sliding window of attitude and velocity and the time the active
gait began; it answers why flying trot is unsafe (switch-down) and why trot is not steady
enough (switch-up). The torso estimate and the step frequency f are passed in per call.
"""
from __future__ import annotations

from collections import deque
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_types import _EPS, OdomState


@dataclass
class _Sample:
    t: float
    roll: float
    pitch: float
    vx: float
    vy: float
    sum_roll: float = 0.0   # running totals of roll and pitch up to and including this
    sum_pitch: float = 0.0  # sample [rad], for O(1) window means


def _fluct(vals: Sequence[float]) -> float:
    """Largest deviation from the window mean."""
    m = sum(vals) / len(vals)
    return max(abs(v - m) for v in vals)


def _cycle_average(vals: Sequence[float], n: int) -> Sequence[float]:
    """Trailing moving average over n samples (one gait cycle): removes the stride-periodic
    oscillation a steady gait always has, keeps drifts and disturbances. Fewer than n
    samples: the values themselves."""
    if n <= 1 or len(vals) <= n:
        return vals
    c = np.cumsum(np.asarray(vals, dtype=float))
    return (c[n - 1:] - np.concatenate(([0.0], c[:-n]))) / n


class StabilityMonitor:
    """The §2.3.4 conditions on the torso estimate: attitude and velocity window, terrain
    inclination, time in the active gait."""

    def __init__(self, cfg: GaitFsmConfig) -> None:
        self.cfg = cfg
        self._samples: deque[_Sample] = deque()
        self._monitor_start: float | None = None
        self._gait_since: float | None = None  # time the active gait began
        self._switched = False                 # gait changed this step (stamp _gait_since)

    def update(self, t: float, odom: OdomState | None) -> None:
        """Sliding window of attitude and velocity for the steady-trot test."""
        if odom is None:
            self._samples.clear()
            self._monitor_start = None
            return
        roll, pitch, _ = odom.rpy()
        v = odom.lin_vel
        if self._monitor_start is None:
            self._monitor_start = t
        s = self._samples
        if s:
            sr, sp = s[-1].sum_roll + roll, s[-1].sum_pitch + pitch
        else:
            sr, sp = roll, pitch
        s.append(_Sample(t, roll, pitch, float(v[0]), float(v[1]), sr, sp))
        while self._samples and self._samples[0].t < t - self.cfg.steady_window - _EPS:
            self._samples.popleft()

    def reset(self) -> None:
        """The gait changed: the steady-trot time restarts (the attitude window goes on, it
        is the baseline for the switch-down deviation test)."""
        self._switched = True

    def stamp(self, t: float) -> None:
        """End of a step at time t: the active gait began now if it changed in this step."""
        if self._switched or self._gait_since is None:
            self._gait_since = t
            self._switched = False

    def unsafe_reason(self, odom: OdomState | None, f: float) -> str:
        """Why flying trot is unsafe now, '' if it is not (§2.3.4 switch-down conditions):
        terrain inclination > psi_limp, attitude off its window mean by more than
        theta_limp / theta_limr, |attitude| > attitude_abs_limit, or no odometry.
        f: the step frequency of the active gait [Hz]."""
        c = self.cfg
        o = odom
        if o is None:
            return "no odometry"
        roll, pitch, _ = o.rpy()
        terrain = self.terrain_reason(odom)
        if terrain:
            return terrain
        if max(abs(pitch), abs(roll)) > c.attitude_abs_limit:
            return (f"|roll|, |pitch| {max(abs(pitch), abs(roll)):.3f} > attitude_abs_limit "
                    f"{c.attitude_abs_limit:.3f} rad")
        s = self._samples
        n = self._cycle_samples(f)
        if len(s) > n >= 1:
            # Attitude averaged over the last gait cycle, against the mean of the window
            # before it: a disturbance (a steady slope is not, and the stride's own
            # oscillation averages out).
            # Sums from the running totals: O(1) per tick instead of O(window).
            first, split, end = s[0], s[-n - 1], s[-1]
            nb = len(s) - n
            dp = abs((end.sum_pitch - split.sum_pitch) / n
                     - (split.sum_pitch - first.sum_pitch + first.pitch) / nb)
            if dp > c.theta_limp:
                return f"pitch deviation {dp:.3f} > theta_limp {c.theta_limp:.3f} rad"
            dr = abs((end.sum_roll - split.sum_roll) / n
                     - (split.sum_roll - first.sum_roll + first.roll) / nb)
            if dr > c.theta_limr:
                return f"roll deviation {dr:.3f} > theta_limr {c.theta_limr:.3f} rad"
        return ""

    def terrain_reason(self, odom: OdomState | None) -> str:
        """The terrain condition of §2.3.4 (switch-down (a), switch-up (b)): why the terrain
        (under the feet and ahead) does not suit flying trot, '' if it does."""
        c = self.cfg
        o = odom
        if o is None:
            return ""
        if self.terrain_steep(odom):
            return (f"terrain inclination {abs(o.terrain_inclination):.3f} > psi_limp "
                    f"{c.psi_limp:.3f} rad")
        if c.terrain_sensor_required and (o.terrain_inclination is None
                                          or not o.terrain_ahead_known):
            return "no terrain inclination measurement ahead"
        return ""

    def terrain_steep(self, odom: OdomState | None) -> bool:
        """The terrain inclination is above psi_limp."""
        o = odom
        return (o is not None and o.terrain_inclination is not None
                and abs(o.terrain_inclination) > self.cfg.psi_limp)

    def _cycle_samples(self, f: float) -> int:
        """Number of attitude samples in one gait cycle of the current gait (f [Hz])."""
        s = self._samples
        if len(s) < 2 or f <= 0.0:
            return 1
        dt = (s[-1].t - s[0].t) / (len(s) - 1)
        return max(1, int(round(1.0 / (f * dt)))) if dt > 0.0 else 1

    def steady_reason(self, t: float, odom: OdomState | None, f: float) -> str:
        """Why trot is not steady enough to switch up (§2.3.4 a-c), '' if it is.
        f: the step frequency of the active gait [Hz]."""
        c = self.cfg
        unsafe = self.unsafe_reason(odom, f)
        if unsafe:
            return unsafe
        win = c.steady_window - _EPS
        if (self._monitor_start is None or t - self._monitor_start < win
                or self._gait_since is None or t - self._gait_since < win):
            return f"trot not yet steady for the {c.steady_window:.2f} s window"
        s = self._samples
        n = self._cycle_samples(f)
        fp = _fluct(_cycle_average([x.pitch for x in s], n))
        if fp > c.theta_limp:
            return f"pitch fluctuation {fp:.3f} > theta_limp {c.theta_limp:.3f} rad"
        fr = _fluct(_cycle_average([x.roll for x in s], n))
        if fr > c.theta_limr:
            return f"roll fluctuation {fr:.3f} > theta_limr {c.theta_limr:.3f} rad"
        fv = max(_fluct(_cycle_average([x.vx for x in s], n)),
                 _fluct(_cycle_average([x.vy for x in s], n)))
        if fv > c.v_lim:
            return f"velocity fluctuation {fv:.3f} > v_lim {c.v_lim:.3f} m/s"
        return ""


__all__ = ["StabilityMonitor"]
