"""Torso virtual wrench, paper eq. 10, with separate stiffness and damping gains.

The paper's eq. 10 (an OCR) reuses k_z, k_alpha, k_beta for the damping terms; the text
names separate damping gains, so d_z, d_alpha, d_beta are separate here.

Frame: everything is in the yaw-aligned frame H (origin B, z up along world z, x the
heading; see interfaces.py). The measured quantities are
  h, hdot   : height of B above ground and its rate (world z rate),
  vx, vy    : torso velocity rotated into H (Rz(yaw)^T v_world),
  alpha,beta: ZYX roll and pitch,
  alphadot  : omega_H[0], betadot: omega_H[1], omega: omega_H[2], omega_H = R_rp omega_body
              (omega_H[1] is exactly betadot; omega_H[0] = alphadot cos beta; omega_H[2] is
              the yaw rate about world z up to an alphadot sin beta term).
Damping on the angular velocity about the H axes is what the torque about those axes
acts on, so it is the physically right damping term.

Signs (REP-103): a positive roll raises the left side; restoring it needs T_x < 0, so
T_x = k_alpha (alpha_d - alpha) + d_alpha (alphadot_d - alphadot); likewise for pitch
(positive pitch = nose down), height and yaw. The output is the wrench the ground must
apply to the torso IN ADDITION to gravity compensation (added in qp.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from scalf_vmc.interfaces import Attitude, TorsoEstimate, TorsoTargets


@dataclass
class TorsoGains:
    """Gains of eq. 10 (SI units). Defaults: config/vmc.yaml explains each value."""

    k_x: float = 1000.0  # eq. 10 k_x: vx velocity gain [N/(m/s)]
    k_y: float = 1000.0  # eq. 10 k_y: vy velocity gain [N/(m/s)]
    k_fx: float = 150.0  # eq. 10 k_xdot: vx feed-forward [N/(m/s)]
    k_fy: float = 150.0  # eq. 10 k_ydot: vy feed-forward [N/(m/s)]
    k_z: float = 8.0e4  # eq. 10 k_z (1st term): height stiffness [N/m]
    d_z: float = 8.0e3  # eq. 10 k_z (2nd term, OCR): height damping [N/(m/s)]
    k_alpha: float = 2.0e4  # eq. 10 k_alpha (1st): roll stiffness [N m/rad]
    d_alpha: float = 1.0e3  # eq. 10 k_alpha (2nd, text: k_alpha-dot): roll damping
    k_beta: float = 4.0e4  # eq. 10 k_beta (1st): pitch stiffness [N m/rad]
    d_beta: float = 2.5e3  # eq. 10 k_beta (2nd, text: k_beta-dot): pitch damping
    k_omega: float = 2.0e3  # eq. 10 k_omega: yaw-rate gain [N m/(rad/s)]
    k_ix: float = 500.0  # not in eq. 10: integral of the vx error [N/m]
    k_iy: float = 500.0  # not in eq. 10: integral of the vy error [N/m]
    i_max: float = 300.0  # clamp of each integral force [N]
    k_iomega: float = 1000.0  # not in eq. 10: integral of the yaw-rate error [N m/rad]
    i_max_yaw: float = 200.0  # clamp of the yaw integral torque [N m]


@dataclass
class TorsoFeedback:
    """Measured torso quantities of eq. 10, in H (see the module docstring)."""

    height: float = 0.0
    height_rate: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    roll_rate: float = 0.0
    pitch_rate: float = 0.0
    yaw_rate: float = 0.0

    def update(self, state: TorsoEstimate, att: Attitude) -> TorsoFeedback:
        """Fill from the estimated state and its attitude (in place); returns self."""
        p = state.position
        v = state.lin_vel_world
        w = state.ang_vel_body
        self.height = float(p[2]) if state.height is None else float(state.height)
        self.height_rate = float(v[2]) if state.height_rate is None else float(state.height_rate)
        cy, sy = math.cos(att.yaw), math.sin(att.yaw)
        vxw, vyw = float(v[0]), float(v[1])
        self.vx = cy * vxw + sy * vyw
        self.vy = -sy * vxw + cy * vyw
        self.roll, self.pitch = att.roll, att.pitch
        r = att.r_rp
        w0, w1, w2 = float(w[0]), float(w[1]), float(w[2])
        self.roll_rate = float(r[0, 0] * w0 + r[0, 1] * w1 + r[0, 2] * w2)
        self.pitch_rate = float(r[1, 0] * w0 + r[1, 1] * w1 + r[1, 2] * w2)
        self.yaw_rate = float(r[2, 0] * w0 + r[2, 1] * w1 + r[2, 2] * w2)
        return self


def virtual_wrench(
    gains: TorsoGains,
    fb: TorsoFeedback,
    tg: TorsoTargets,
    stand_height: float,
    out: np.ndarray | None = None,
) -> np.ndarray:
    """Eq. 10: (F_x, F_y, F_z, T_x, T_y, T_z) in H [N, N m], without gravity.

    `stand_height` replaces tg.height when that is None."""
    if out is None:
        out = np.empty(6)
    h_d = stand_height if tg.height is None else tg.height
    sc = tg.velocity_force_scale
    out[0] = sc * (gains.k_x * (tg.vx - fb.vx) + gains.k_fx * tg.vx)
    out[1] = sc * (gains.k_y * (tg.vy - fb.vy) + gains.k_fy * tg.vy)
    out[2] = gains.k_z * (h_d - fb.height) + gains.d_z * (tg.height_rate - fb.height_rate)
    out[3] = gains.k_alpha * (tg.roll - fb.roll) + gains.d_alpha * (tg.roll_rate - fb.roll_rate)
    out[4] = gains.k_beta * (tg.pitch - fb.pitch) + gains.d_beta * (
        tg.pitch_rate - fb.pitch_rate
    )
    out[5] = gains.k_omega * (tg.yaw_rate - fb.yaw_rate)
    return out
