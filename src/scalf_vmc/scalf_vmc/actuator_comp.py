"""Compensation of the actuators' torque lag (not in the paper; pure Python, no rclpy).

`TorqueLoop` closes a torque loop on the measured joint effort of the stance legs;
`TorqueLead` is an open-loop lead filter (kept for comparison, off in vmc.yaml).

A hydraulic joint does not produce the commanded torque at once: valve and oil column make
it follow the command roughly through a first-order lag of time constant T (IIT DLS's
HyQReal model: two cascaded first-order filters, 14-47 ms). `TorqueLead` sends the command
through the lead filter

    C(s) = (1 + T s) / (1 + a T s),    0 < a < 1,

which cancels a first-order lag of time constant T up to the frequency 1 / (a T) and raises
the high-frequency gain by at most 1 / a. T is the actuators' nominal time constant (a
property of the valves, from their data sheet), not a value the simulator uses; T = 0 turns
the filter off. Discretised with backward Euler at the control period.
"""

from __future__ import annotations

import math

import numpy as np


class TorqueLead:
    """Lead filter on the 12 joint torque commands (JOINT_NAMES order)."""

    def __init__(self, time_constant: float, ratio: float, n: int = 12) -> None:
        """time_constant: T [s] (0: off); ratio: a in (0, 1] [-]."""
        if not (math.isfinite(time_constant) and time_constant >= 0.0):
            raise ValueError(f"actuator lead time constant must be >= 0, got {time_constant}")
        if not (math.isfinite(ratio) and 0.0 < ratio <= 1.0):
            raise ValueError(f"actuator lead ratio must be in (0, 1], got {ratio}")
        self.T = float(time_constant)
        self.a = float(ratio)
        self._u_prev = np.zeros(n)
        self._y = np.zeros(n)
        self._started = False

    @property
    def enabled(self) -> bool:
        """False when T = 0 (commands pass unchanged)."""
        return self.T > 0.0

    def reset(self) -> None:
        """Forget the history: the next command passes unchanged."""
        self._started = False

    def apply(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """The lead-filtered command for the desired torques `tau` [N m] (in place)."""
        if not self.enabled:
            return tau
        if not self._started or not (dt > 0.0):
            np.copyto(self._u_prev, tau)
            np.copyto(self._y, tau)
            self._started = True
            return tau
        aT = self.a * self.T
        y = (aT * self._y + dt * tau + self.T * (tau - self._u_prev)) / (aT + dt)
        np.copyto(self._u_prev, tau)
        np.copyto(self._y, y)
        np.copyto(tau, y)
        return tau


class TorqueLoop:
    """Torque loop of the joints on the measured joint effort (JOINT_NAMES order).

    u = tau + K (tau - effort), K = K_stance on stance legs and K_swing on swing legs: a joint
    whose torque lags its command is driven harder by K times the shortfall the effort
    sensor reads, and at steady state u = tau. With a first-order actuator of time constant
    T and a reading one tick old, the closed loop follows a step with a time constant of
    about T / (1 + K). An actuator without lag (a perfect torque source, the sim's `ideal`
    profile) reads back its last command, so there the loop's only pole is at -K: it needs
    K < 1, and K = 0 is the right loop for it."""

    def __init__(self, gain_stance: float, gain_swing: float) -> None:
        """gain_stance, gain_swing: K [-], >= 0 (both 0: off)."""
        for name, k in (("stance", gain_stance), ("swing", gain_swing)):
            if not (math.isfinite(k) and k >= 0.0):
                raise ValueError(f"torque loop gain ({name}) must be finite and >= 0, got {k}")
        self.gain_stance = float(gain_stance)
        self.gain_swing = float(gain_swing)
        self._k = np.zeros(12)

    @property
    def enabled(self) -> bool:
        """False when both gains are 0 (commands pass unchanged)."""
        return self.gain_stance > 0.0 or self.gain_swing > 0.0

    def apply(self, tau: np.ndarray, effort: np.ndarray | None,
              stance_mask4: list[bool]) -> np.ndarray:
        """The command for the desired torques `tau` [N m] (in place), from the measured
        `effort` [N m] (12, JOINT_NAMES order; None: no reading, tau passes). ValueError on
        a reading of the wrong size or not finite."""
        if not self.enabled or effort is None:
            return tau
        eff = np.asarray(effort, dtype=float)
        if eff.shape != (12,) or not np.all(np.isfinite(eff)):
            raise ValueError(f"joint effort must be 12 finite numbers, got {effort!r}")
        for i in range(4):
            self._k[3 * i:3 * i + 3] = self.gain_stance if stance_mask4[i] else self.gain_swing
        tau += self._k * (tau - eff)
        return tau
