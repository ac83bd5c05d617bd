"""Leg-kinematics measurements of the state estimator.

Per foot, the world relative position R p_b and the torso velocity -R (J qd + w x p_b) the
leg implies with its foot at rest, and the velocity of a rolling foot sphere's centre: the
leg measurements that replace the paper's inertia-filtered leg velocity (§3.1; design in
docs/estimator.md, Measurements). Written out in floats for speed.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

from scalf_description.kinematics import LegKinematics
from scalf_estimator.estimator_types import NUM_LEGS


class LegOdometry:
    """The robot's leg kinematics (``kin``) evaluated for the filter's measurements."""

    def __init__(self, robot_params: Any) -> None:
        """Take the robot parameters (leg lengths, hip positions, foot radius)."""
        self.kin = LegKinematics(robot_params)
        self._hips = [tuple(float(v) for v in h) for h in self.kin.hip_positions]
        self._side_l0 = [s * self.kin.l0 for s in self.kin.side]
        self._foot_radius = float(robot_params.foot_radius)

    def measurements(self, q12: np.ndarray, qd12: np.ndarray, R: np.ndarray,
                     omega: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World relative foot positions R p_b (4, 3) and body velocities -R(Jqd+w x p_b).

        The leg kinematics of ``LegKinematics.foot_in_body`` / ``jacobian`` (same lengths
        and signs, checked against them by a unit test), written out in floats: on 3-vectors
        numpy's per-call overhead was half of the whole update.
        """
        kin = self.kin
        l1, l2 = kin.l1, kin.l2
        wx, wy, wz = omega.tolist()
        q, qd = q12.tolist(), qd12.tolist()
        hips = self._hips
        rel, vel = [], []
        for i in range(NUM_LEGS):
            q0, q1, q2 = q[3 * i], q[3 * i + 1], q[3 * i + 2]
            d0, d1, d2 = qd[3 * i], qd[3 * i + 1], qd[3 * i + 2]
            b = self._side_l0[i]
            s0, c0 = math.sin(q0), math.cos(q0)
            s1, c1 = math.sin(q1), math.cos(q1)
            s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
            a = -l1 * s1 - l2 * s12
            c = -l1 * c1 - l2 * c12
            hx, hy, hz = hips[i]
            px, py, pz = hx + a, hy + c0 * b - s0 * c, hz + s0 * b + c0 * c
            # J qd, J = [[0, c, -l2 c12], [-s0 b - c0 c, s0 a, -s0 l2 s12],
            #            [c0 b - s0 c, -c0 a, c0 l2 s12]]
            jx = c * d1 - l2 * c12 * d2
            jy = (-s0 * b - c0 * c) * d0 + s0 * a * d1 - s0 * l2 * s12 * d2
            jz = (c0 * b - s0 * c) * d0 - c0 * a * d1 + c0 * l2 * s12 * d2
            rel.append((px, py, pz))
            vel.append((jx + wy * pz - wz * py, jy + wz * px - wx * pz, jz + wx * py - wy * px))
        rt = R.T
        return np.array(rel) @ rt, -(np.array(vel) @ rt)

    def rolling_velocity(self, q12: np.ndarray, qd12: np.ndarray, R: np.ndarray,
                         omega: np.ndarray, gradient: Any) -> np.ndarray:
        """World velocity (4, 3) of each foot centre when its sphere rolls without slipping.

        The shank turns at w = w_body + qd_roll x + (qd_pitch + qd_knee) R_x(q_roll) y (body
        frame); the contact point r n below the centre (n: the ground plane's normal, of the
        world ``gradient`` dz/dx, dz/dy) is at rest, so the centre moves at R w x r n.
        """
        gx, gy = gradient
        k = self._foot_radius / math.sqrt(1.0 + gx * gx + gy * gy)
        nx, ny, nz = -gx * k, -gy * k, k
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
        wbx, wby, wbz = omega.tolist()
        q, qd = q12.tolist(), qd12.tolist()
        out = []
        for i in range(NUM_LEGS):
            sp = qd[3 * i + 1] + qd[3 * i + 2]
            bx = wbx + qd[3 * i]
            by = wby + sp * math.cos(q[3 * i])
            bz = wbz + sp * math.sin(q[3 * i])
            wx = r00 * bx + r01 * by + r02 * bz
            wy = r10 * bx + r11 * by + r12 * bz
            wz = r20 * bx + r21 * by + r22 * bz
            out.append((wy * nz - wz * ny, wz * nx - wx * nz, wx * ny - wy * nx))
        return np.array(out)
