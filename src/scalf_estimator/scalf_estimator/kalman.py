"""The 18-state linear Kalman filter of the torso state estimator.

state x = [p (3), v (3), f_0 .. f_3 (4 x 3)], all in the world frame ``odom`` (REP-105):
p torso position (base_link origin B), v torso linear velocity, f_i foot i position.
IMU prediction, the foot process model (stance, swing, rolling spheres, trust inflation),
the IMU-against-legs check that raises the acceleration noise, and the correction with the
leg measurements (relative position, stance velocity, foot height on the ground plane):
the fixes paper §3.1 asks for (docs/estimator.md, Prediction, Measurements, IMU against
legs). Which feet are stance, their trust and the plane height come from the caller.
"""
from __future__ import annotations

import numpy as np

from scalf_estimator.estimator_config import EstimatorConfig
from scalf_estimator.estimator_types import NUM_LEGS

NUM_STATES = 18

_P, _V = slice(0, 3), slice(3, 6)


def _build_h_full() -> np.ndarray:
    """Measurement matrix of every possible row: 12 rel. position, 12 velocity, 4 height."""
    h = np.zeros((28, NUM_STATES))
    for i in range(NUM_LEGS):
        for k in range(3):
            h[3 * i + k, k] = -1.0
            h[3 * i + k, 6 + 3 * i + k] = 1.0
            h[12 + 3 * i + k, 3 + k] = 1.0
        h[24 + i, 6 + 3 * i + 2] = 1.0
    return h


class TorsoFeetKf:
    """State ``x`` (18,) and covariance ``P`` (18, 18) of torso and feet; one
    predict / check / foot-process / correct sequence per tick, driven by the facade."""

    def __init__(self, config: EstimatorConfig) -> None:
        """Take the estimator config (noises)."""
        self.cfg = config
        self._h_full = _build_h_full()
        self._mask28 = np.ones(28, dtype=bool)
        self._r_pos = np.full(12, config.foot_position_meas_noise ** 2)
        sv, svz = config.foot_velocity_meas_noise, config.foot_velocity_meas_noise_z
        self._r_vel = np.array([sv, sv, svz]) ** 2
        sf, sfz = config.foot_stance_process_noise, config.foot_stance_process_noise_z
        self._q_foot_stance = np.array([sf, sf, sfz]) ** 2
        i3 = np.arange(3)
        self._flat_pp = i3 * (NUM_STATES + 1)
        self._flat_vv = (i3 + 3) * (NUM_STATES + 1)
        self._flat_pv = np.concatenate((i3 * NUM_STATES + i3 + 3, (i3 + 3) * NUM_STATES + i3))
        self._flat_ff = np.arange(6, NUM_STATES) * (NUM_STATES + 1)
        self.reset()

    def reset(self) -> None:
        """Zero state, unit covariance, no IMU-leg disagreement."""
        self.x = np.zeros(NUM_STATES)
        self.P = np.eye(NUM_STATES)
        self._mismatch = np.zeros(3)  # leaky integral of legs' minus predicted velocity

    def initialise(self, p: np.ndarray, v: np.ndarray, rel: np.ndarray) -> None:
        """Torso at ``p`` with velocity ``v``, feet at p + ``rel`` (4, 3); initial P."""
        self.x[:] = 0.0
        self.x[_P] = p
        self.x[_V] = v
        self.x[6:] = (p + rel).reshape(12)
        var = np.full(NUM_STATES, self.cfg.foot_position_meas_noise ** 2)
        var[_P] = self.cfg.initial_position_std ** 2
        var[_V] = self.cfg.initial_velocity_std ** 2
        self.P = np.diag(var)

    def predict_state(self, acc_world: np.ndarray, dt: float) -> None:
        """IMU prediction of the state: p += v dt + a dt^2 / 2, v += a dt."""
        x = self.x
        x[_P] += x[_V] * dt + 0.5 * dt * dt * acc_world
        x[_V] += acc_world * dt

    def predict_covariance(self, accel_noise: float, dt: float) -> None:
        """IMU prediction of the covariance (white acceleration of std ``accel_noise``)."""
        cfg = self.cfg
        P = self.P
        if dt > 0.0:
            P[0:3, :] += dt * P[3:6, :]
            P[:, 0:3] += dt * P[:, 3:6]
            qa = accel_noise ** 2
            pflat = P.reshape(-1)  # a view: P is C-contiguous
            pflat[self._flat_pp] += qa * dt ** 3 / 3.0 + cfg.position_process_noise ** 2 * dt
            pflat[self._flat_vv] += qa * dt
            pflat[self._flat_pv] += qa * dt ** 2 / 2.0

    def check_imu_legs(self, joint_ok: bool, stance: np.ndarray, trust: np.ndarray,
                       vel: np.ndarray | None, accel_noise: float, dt: float) -> bool:
        """The IMU against the legs; True (and the acceleration noise raised) on a mismatch.

        ``vel`` (4, 3) are the torso velocities the legs imply (used with ``joint_ok``).
        """
        cfg = self.cfg
        x, P = self.x, self.P
        # --- IMU against the legs: the stance legs' (trust-weighted) mean velocity minus the
        # predicted one, integrated with a leak. A foot sinking into a compliant ground or
        # springing back makes the two disagree by at most the compression; a larger
        # disagreement means the prediction missed something (an impact beyond the
        # accelerometer's range, a bad sample): the acceleration noise is then raised to
        # ``imu_fault_accel_noise`` for the tick, so the legs take the velocity over
        tau_m = cfg.imu_leg_mismatch_time_constant
        self._mismatch *= tau_m / (tau_m + dt) if tau_m > 0.0 else 0.0
        mismatch = False
        if joint_ok and stance.any() and dt > 0.0:
            w = trust * stance
            self._mismatch += ((w @ vel) / w.sum() - x[_V]) * dt
            d2 = float(self._mismatch @ self._mismatch)
            if d2 > cfg.imu_leg_mismatch_distance ** 2:
                mismatch = True
                qx = max(cfg.imu_fault_accel_noise ** 2 - accel_noise ** 2, 0.0)
                pflat = P.reshape(-1)
                pflat[self._flat_pp] += qx * dt ** 3 / 3.0
                pflat[self._flat_vv] += qx * dt
                pflat[self._flat_pv] += qx * dt ** 2 / 2.0
        return mismatch

    def predict_feet(self, v_roll: np.ndarray | None, stance: np.ndarray, trust: np.ndarray,
                     dt: float) -> np.ndarray:
        """Foot process model; returns the trust inflation (4,) of the stance noises."""
        cfg = self.cfg
        x, P = self.x, self.P
        # --- foot process model (after the slip decision, so a slipping foot floats free):
        # a stance foot's centre moves as its sphere rolls
        if v_roll is not None and dt > 0.0:
            x[6:] += (v_roll * stance[:, None]).reshape(12) * dt
        inflate = 1.0 + (1.0 - trust) * cfg.low_trust_inflation
        if dt > 0.0:
            q_st = np.outer(inflate * dt, self._q_foot_stance)
            q_foot = np.where(stance[:, None], q_st, cfg.foot_swing_process_noise ** 2 * dt)
            P.reshape(-1)[self._flat_ff] += q_foot.reshape(12)
        return inflate

    def anchor_heights(self, feet: np.ndarray, z: np.ndarray, std: float) -> None:
        """Correct the height of each ``feet`` (4,) bool foot to ``z`` (4,) [m] with noise
        ``std`` [m], the gain of a Kalman update, with P kept: the residual is a bias the
        model does not carry (the compression the stance feet lagged), not new information
        that makes the state more certain.
        """
        for i in np.flatnonzero(feet):
            j = 6 + 3 * int(i) + 2
            pht = self.P[:, j]
            self.x += pht * ((float(z[i]) - self.x[j]) / (pht[j] + std * std))

    def correct(self, rel: np.ndarray, vel: np.ndarray, ground: np.ndarray,
                stance: np.ndarray, use_h: np.ndarray, inflate: np.ndarray) -> None:
        """Correct with every foot's relative position, the stance feet's velocity and the
        ``use_h`` feet's height on the plane (``ground`` (4,), foot-centre heights)."""
        cfg = self.cfg
        x, P = self.x, self.P
        mask = self._mask28
        mask[12:24] = np.repeat(stance, 3)
        mask[24:] = use_h
        z = np.concatenate((rel.reshape(12), vel.reshape(12), ground))[mask]
        r_var = np.concatenate((
            self._r_pos,
            np.outer(inflate, self._r_vel).reshape(12),
            cfg.foot_height_meas_noise ** 2 * inflate,
        ))[mask]
        h = self._h_full[mask]
        pht = P @ h.T
        s = h @ pht
        s.reshape(-1)[:: s.shape[0] + 1] += r_var
        k = np.linalg.solve(s, pht.T).T
        x += k @ (z - h @ x)
        P -= k @ pht.T
        self.P = P = 0.5 * (P + P.T)
