"""Leg-level control: stance torque mapping, swing spring-damper (eq. 12-13), torque
clamping and the swing <-> stance gain ramps of §2.3.3.

Sign of the stance mapping. The QP returns f, the ground reaction force ON THE ROBOT at a
stance foot (in the leg = body frame axes). The leg is massless (§2.3.1), so in statics the
actuator torques tau and the contact force balance: tau + J^T f = 0, where J = dp/dq is the
foot Jacobian in the leg frame. Hence

    tau = -J^T f = J^T (-f),

i.e. eq. 13 applied to the force the foot pushes ON THE GROUND (-f). Power check: with the
foot fixed on the ground and the body rising by dz > 0, the foot moves by dp = -dz e_z in
the leg frame and the actuators deliver tau . dq = -f . J dq = f_z dz > 0 for a supporting
force f_z > 0: they do positive work lifting the body. tests/unit/test_vmc_core.py checks
this with the real kinematics.

Swing (eq. 12-13): f = K_p (p_d - p) + K_d (v_d - v) is the virtual force the foot is
driven with, tau = J^T f.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


_T_EPS = 1e-9  # [s] a ramp this close to its end is done (float sums of dt)


@dataclass
class LegGains:
    """Per-leg gains. kp, kd: eq. 12 k_px, k_py, k_pz / k_dx, k_dy, k_dz in the leg frame
    [N/m, N s/m]; force_weight: share of the QP f_z range the foot may take (0 swing, 1
    stance; §2.3.3 ramps it on touch-down)."""

    kp: np.ndarray = field(default_factory=lambda: np.zeros(3))
    kd: np.ndarray = field(default_factory=lambda: np.zeros(3))
    force_weight: float = 0.0

    def copy(self) -> LegGains:
        """Deep copy."""
        return LegGains(self.kp.copy(), self.kd.copy(), float(self.force_weight))


class GainRamp:
    """Linear ramp of LegGains from the value at `start` to a target over a duration."""

    def __init__(self, gains: LegGains) -> None:
        self.current = gains.copy()
        self._from = gains.copy()
        self.target = gains.copy()
        self.duration = 0.0
        self.elapsed = 0.0

    @property
    def done(self) -> bool:
        """True once the current gains equal the target."""
        return self.progress >= 1.0

    @property
    def progress(self) -> float:
        """Fraction of the ramp done, 0..1 (1 within _T_EPS of the end: summed dt)."""
        if self.elapsed >= self.duration - _T_EPS:
            return 1.0
        return self.elapsed / self.duration

    def start(self, target: LegGains, duration: float, weight_from: float | None = None
              ) -> None:
        """Ramp from the current gains to `target` in `duration` s (<= 0: jump now).

        weight_from: start the force weight from this value instead of the current one."""
        np.copyto(self._from.kp, self.current.kp)
        np.copyto(self._from.kd, self.current.kd)
        self._from.force_weight = (self.current.force_weight if weight_from is None
                                   else float(weight_from))
        np.copyto(self.target.kp, target.kp)
        np.copyto(self.target.kd, target.kd)
        self.target.force_weight = float(target.force_weight)
        self.duration = max(0.0, float(duration))
        self.elapsed = 0.0
        self._apply()

    def set(self, gains: LegGains) -> None:
        """Jump to `gains` with no ramp."""
        self.start(gains, 0.0)

    def step(self, dt: float) -> LegGains:
        """Advance by dt >= 0 s; returns `current` (reused object)."""
        if dt > 0.0:
            self.elapsed += dt
        self._apply()
        return self.current

    def _apply(self) -> None:
        s = self.progress
        c, a, b = self.current, self._from, self.target
        np.subtract(b.kp, a.kp, out=c.kp)
        c.kp *= s
        c.kp += a.kp
        np.subtract(b.kd, a.kd, out=c.kd)
        c.kd *= s
        c.kd += a.kd
        c.force_weight = a.force_weight + s * (b.force_weight - a.force_weight)
        if s >= 1.0:  # end exactly on the target (no rounding residue)
            np.copyto(c.kp, b.kp)
            np.copyto(c.kd, b.kd)
            c.force_weight = b.force_weight


def stance_torque(jac: np.ndarray, f_grf: np.ndarray, out: np.ndarray | None = None
                  ) -> np.ndarray:
    """tau = -J^T f_grf: torques that make the foot push -f_grf on the ground (3,)."""
    out = np.matmul(f_grf, jac, out=out)  # (J^T f)^T = f^T J
    np.negative(out, out=out)
    return out


def swing_force(
    kp: np.ndarray,
    kd: np.ndarray,
    p_des: np.ndarray,
    p: np.ndarray,
    v_des: np.ndarray,
    v: np.ndarray,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 12: f = K_p (p_d - p) + K_d (v_d - v), per axis, leg frame (3,)."""
    if out is None:
        out = np.empty(3)
    out[0] = kp[0] * (p_des[0] - p[0]) + kd[0] * (v_des[0] - v[0])
    out[1] = kp[1] * (p_des[1] - p[1]) + kd[1] * (v_des[1] - v[1])
    out[2] = kp[2] * (p_des[2] - p[2]) + kd[2] * (v_des[2] - v[2])
    return out


def swing_torque(jac: np.ndarray, f: np.ndarray, out: np.ndarray | None = None
                 ) -> np.ndarray:
    """Eq. 13: tau = J^T f (3,)."""
    return np.matmul(f, jac, out=out)


def clamp_torques(tau: np.ndarray, limits: np.ndarray, clamped: np.ndarray | None = None
                  ) -> int:
    """Clamp tau to [-limits, limits] in place; mark clamped joints in `clamped` (bool).

    Returns the number of clamped joints. Non-finite torques are set to 0 and counted."""
    count = 0
    for k in range(tau.shape[0]):
        t, lim = float(tau[k]), float(limits[k])
        hit = True
        if t != t or t in (np.inf, -np.inf):
            tau[k] = 0.0
        elif t > lim:
            tau[k] = lim
        elif t < -lim:
            tau[k] = -lim
        else:
            hit = False
        if clamped is not None:
            clamped[k] = hit
        count += hit
    return count
