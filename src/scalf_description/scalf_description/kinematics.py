"""Leg kinematics of SCalf-III (paper §2.1, Fig. 1a), pure Python (no rclpy).

Leg frame {O_i}: origin on the hip A/A (roll) axis at hip_positions[i], axes parallel to
the body frame (docs/conventions.md). Joints: hip_roll q0 about +x at the origin;
hip_pitch q1 about +y at (0, s L0, 0) in the rolled frame (s = -1 right, +1 left legs);
knee q2 about +y, L1 below the hip pitch joint; foot sphere centre L2 below the knee.
At q = 0 the leg hangs straight down. With a = -L1 sin q1 - L2 sin(q1 + q2),
c = -L1 cos q1 - L2 cos(q1 + q2) and b = s L0:

    p = (a, cos q0 b - sin q0 c, sin q0 b + cos q0 c)

Single configurations (q of shape (3,)) take a scalar fast path (500 Hz x 4 legs);
arrays of shape (..., 3) are evaluated vectorised.
"""
from __future__ import annotations

import math

import numpy as np

from scalf_description.params import LEG_NAMES, NUM_LEGS, RobotParams


def leg_index(leg: int | str) -> int:
    """Leg index 0..3 from an index or a short name ('rf', 'lf', 'rh', 'lh')."""
    if isinstance(leg, str):
        try:
            return LEG_NAMES.index(leg.lower())
        except ValueError:
            raise ValueError(f"unknown leg {leg!r}; known: {LEG_NAMES}") from None
    i = int(leg)
    if not 0 <= i < NUM_LEGS or i != leg:
        raise ValueError(f"leg index must be 0..3, got {leg!r}")
    return i


class LegKinematics:
    """Forward/inverse kinematics and foot Jacobians of the four legs."""

    def __init__(self, params: RobotParams, reach_tol: float = 1e-9) -> None:
        self.l0 = float(params.l0)
        self.l1 = float(params.l1)
        self.l2 = float(params.l2)
        self.side = tuple(float(s) for s in params.side_sign)
        self.knee_sign = tuple(float(k) for k in params.knee_sign)
        self.hip_positions = np.array(params.hip_positions, dtype=float)
        self.hip_positions.setflags(write=False)
        self.reach_tol = float(reach_tol)
        self._stand_feet = np.array(params.stand_foot_positions, dtype=float)
        self._crouch_leg_z = float(params.crouch_leg_z)

    # ------------------------------------------------------------------ forward
    def fk(self, leg: int | str, q: np.ndarray) -> np.ndarray:
        """Foot (sphere centre) position in the leg frame {O_i}, (3,) or (..., 3) [m]."""
        i = leg_index(leg)
        q = np.asarray(q, dtype=float)
        b = self.side[i] * self.l0
        l1, l2 = self.l1, self.l2
        if q.shape == (3,):
            q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
            s0, c0 = math.sin(q0), math.cos(q0)
            a = -l1 * math.sin(q1) - l2 * math.sin(q1 + q2)
            c = -l1 * math.cos(q1) - l2 * math.cos(q1 + q2)
            return np.array((a, c0 * b - s0 * c, s0 * b + c0 * c))
        _check_batch(q)
        q0, q1, q12 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
        s0, c0 = np.sin(q0), np.cos(q0)
        a = -l1 * np.sin(q1) - l2 * np.sin(q12)
        c = -l1 * np.cos(q1) - l2 * np.cos(q12)
        return np.stack((a, c0 * b - s0 * c, s0 * b + c0 * c), axis=-1)

    def jacobian(self, leg: int | str, q: np.ndarray) -> np.ndarray:
        """Foot Jacobian dp/dq in the leg (= body) frame, (3, 3) or (..., 3, 3)."""
        i = leg_index(leg)
        q = np.asarray(q, dtype=float)
        b = self.side[i] * self.l0
        l1, l2 = self.l1, self.l2
        if q.shape == (3,):
            q0, q1, q2 = float(q[0]), float(q[1]), float(q[2])
            s0, c0 = math.sin(q0), math.cos(q0)
            s1, c1 = math.sin(q1), math.cos(q1)
            s12, c12 = math.sin(q1 + q2), math.cos(q1 + q2)
            a = -l1 * s1 - l2 * s12
            c = -l1 * c1 - l2 * c12
            return np.array((
                (0.0, c, -l2 * c12),
                (-s0 * b - c0 * c, s0 * a, -s0 * l2 * s12),
                (c0 * b - s0 * c, -c0 * a, c0 * l2 * s12),
            ))
        _check_batch(q)
        q0, q1, q12 = q[..., 0], q[..., 1], q[..., 1] + q[..., 2]
        s0, c0 = np.sin(q0), np.cos(q0)
        s12, c12 = np.sin(q12), np.cos(q12)
        a = -l1 * np.sin(q1) - l2 * s12
        c = -l1 * np.cos(q1) - l2 * c12
        zero = np.zeros_like(q0)
        rows = (
            np.stack((zero, c, -l2 * c12), axis=-1),
            np.stack((-s0 * b - c0 * c, s0 * a, -s0 * l2 * s12), axis=-1),
            np.stack((c0 * b - s0 * c, -c0 * a, c0 * l2 * s12), axis=-1),
        )
        return np.stack(rows, axis=-2)

    def foot_in_body(self, leg: int | str, q: np.ndarray) -> np.ndarray:
        """Foot position in the body frame: hip_positions[i] + fk(i, q)."""
        i = leg_index(leg)
        return self.hip_positions[i] + self.fk(i, q)

    # ------------------------------------------------------------------ inverse
    def ik(self, leg: int | str, p: np.ndarray) -> np.ndarray:
        """Joint angles (3,) putting the foot at p (3,) in the leg frame.

        Branch: leg below the roll axis (c < 0) and the knee sign of params.knee_sign
        (the home-pose branch). Joint limits are not checked. Raises ValueError if p is
        out of reach (closer than L0 to the roll axis, or beyond |L1 - L2|..L1 + L2)."""
        i = leg_index(leg)
        p = np.asarray(p, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise ValueError(f"ik: p must be 3 finite numbers, got {p!r}")
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        l0, l1, l2, tol = self.l0, self.l1, self.l2, self.reach_tol
        b = self.side[i] * l0
        r2 = y * y + z * z - l0 * l0
        if r2 < -tol:
            raise ValueError(f"ik: {LEG_NAMES[i]} foot {p.tolist()} is closer than L0 to the "
                             "hip roll axis")
        c = -math.sqrt(max(r2, 0.0))
        q0 = math.atan2(z, y) - math.atan2(c, b)
        q0 = (q0 + math.pi) % (2.0 * math.pi) - math.pi
        d = (x * x + c * c - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
        if d > 1.0 + tol or d < -1.0 - tol:
            dist = math.sqrt(x * x + c * c)
            raise ValueError(f"ik: {LEG_NAMES[i]} foot {p.tolist()} out of reach (sagittal "
                             f"distance {dist:.4f} m, reach {abs(l1 - l2):.4f}.."
                             f"{l1 + l2:.4f} m)")
        q2 = self.knee_sign[i] * math.acos(min(1.0, max(-1.0, d)))
        k1 = l1 + l2 * math.cos(q2)
        k2 = l2 * math.sin(q2)
        q1 = math.atan2(-x, -c) - math.atan2(k2, k1)
        q1 = (q1 + math.pi) % (2.0 * math.pi) - math.pi
        return np.array((q0, q1, q2))

    # ------------------------------------------------------------------ all legs
    def fk_all(self, q12: np.ndarray) -> np.ndarray:
        """(4, 3) foot positions in the leg frames from the 12 joint angles (leg-major)."""
        q = _as_q12(q12)
        return np.stack([self.fk(i, q[i]) for i in range(NUM_LEGS)])

    def foot_in_body_all(self, q12: np.ndarray) -> np.ndarray:
        """(4, 3) foot positions in the body frame."""
        return self.hip_positions + self.fk_all(q12)

    def jacobian_all(self, q12: np.ndarray) -> np.ndarray:
        """(4, 3, 3) foot Jacobians in the leg (= body) frame."""
        q = _as_q12(q12)
        return np.stack([self.jacobian(i, q[i]) for i in range(NUM_LEGS)])

    def ik_all(self, p43: np.ndarray) -> np.ndarray:
        """(12,) joint angles from (4, 3) foot positions in the leg frames."""
        p = np.asarray(p43, dtype=float)
        if p.shape != (NUM_LEGS, 3):
            raise ValueError(f"ik_all: expected shape (4, 3), got {p.shape}")
        return np.concatenate([self.ik(i, p[i]) for i in range(NUM_LEGS)])

    def crouch_q(self) -> np.ndarray:
        """(12,) joint angles of the crouch: the stand's foot positions at the robot's
        `crouch_leg_z` (the sim's crouched spawn and the VMC's fall behaviour)."""
        feet = self._stand_feet.copy()
        feet[:, 2] = self._crouch_leg_z
        return self.ik_all(feet)


def _check_batch(q: np.ndarray) -> None:
    if q.ndim < 1 or q.shape[-1] != 3:
        raise ValueError(f"q must have shape (3,) or (..., 3), got {q.shape}")


def _as_q12(q12: np.ndarray) -> np.ndarray:
    q = np.asarray(q12, dtype=float)
    if q.shape != (12,):
        raise ValueError(f"expected 12 joint angles, got shape {q.shape}")
    return q.reshape(NUM_LEGS, 3)
