"""IMU sample checks and the torso attitude of the state estimator.

``ImuAttitude`` validates each IMU sample (``None``, non-finite, non-unit quaternion, out of
range, not newer than the last stamp), runs the complementary attitude filter (gyro
integration pulled toward the AHRS quaternion, which is a noisy measurement, never the
truth) and gives the world acceleration a = R (f_imu - b_a) + g the Kalman prediction uses,
holding the last good one over a short dropout. Design: docs/estimator.md (Orientation,
Prediction; the paper §3.1 fixes need the IMU to carry the flight).
"""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from scalf_estimator.estimator_config import EstimatorConfig


def quat_to_matrix(q: np.ndarray) -> np.ndarray:
    """Rotation matrix of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


def quat_integrate(q: np.ndarray, omega_body: np.ndarray, dt: float) -> np.ndarray:
    """q * exp(omega dt / 2): integrate a body angular velocity over dt (w, x, y, z)."""
    angle = float(np.linalg.norm(omega_body)) * dt
    if angle < 1e-12:
        return q
    axis = omega_body / np.linalg.norm(omega_body)
    s = math.sin(0.5 * angle)
    dw, dx, dy, dz = math.cos(0.5 * angle), axis[0] * s, axis[1] * s, axis[2] * s
    w, x, y, z = q
    out = np.array(
        [
            w * dw - x * dx - y * dy - z * dz,
            w * dx + x * dw + y * dz - z * dy,
            w * dy - x * dz + y * dw + z * dx,
            w * dz + x * dy - y * dx + z * dw,
        ]
    )
    return out / np.linalg.norm(out)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """3-vector cross product (cheaper than np.cross for single vectors)."""
    return np.array(
        [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
    )


class ImuAttitude:
    """IMU memory: orientation ``quat`` / ``R`` (body -> world), body rate ``omega``, the
    accepted specific force and the last good world acceleration; biases are kept across
    :meth:`reset`."""

    def __init__(self, config: EstimatorConfig, gravity: float) -> None:
        """Take the estimator config and the gravity magnitude g0 [m/s^2]."""
        self.cfg = config
        self._gravity = np.array([0.0, 0.0, -float(gravity)])
        self._r_imu = np.asarray(config.imu_position_body, dtype=float).reshape(3)
        self.gyro_bias = np.asarray(config.gyro_bias, dtype=float).reshape(3).copy()
        self.accel_bias = np.asarray(config.accel_bias, dtype=float).reshape(3).copy()
        self.reset()

    def reset(self) -> None:
        """Forget the attitude and the IMU samples (not the biases)."""
        self.quat = np.array([1.0, 0.0, 0.0, 0.0])
        self.R = np.eye(3)
        self.omega = np.zeros(3)
        self._q_meas = self.quat.copy()
        self._omega_prev: np.ndarray | None = None  # None: attitude not initialised
        self._att_samples = 0  # IMU samples fused since the attitude was (re)initialised
        self._att_outlier_time = 0.0  # how long the IMU quaternion has been an outlier [s]
        self.attitude_outliers = 0  # IMU quaternions rejected as outliers (count)
        self._f_body = np.zeros(3)
        self._acc_world_good = np.zeros(3)
        self._imu_bad_time = 0.0
        self._imu_stamp: float | None = None

    def set_bias(self, gyro_bias: Sequence[float] | None = None,
                 accel_bias: Sequence[float] | None = None) -> None:
        """Hook for an external bias estimate (body frame, rad/s and m/s^2)."""
        if gyro_bias is not None:
            self.gyro_bias = np.asarray(gyro_bias, dtype=float).reshape(3).copy()
        if accel_bias is not None:
            self.accel_bias = np.asarray(accel_bias, dtype=float).reshape(3).copy()

    def accept(self, quat: Any, gyro: Any, accel: Any, stamp: float | None) -> bool:
        """Validate an IMU sample; on success store orientation, rate and specific force."""
        if quat is None or gyro is None or accel is None:
            return False
        if stamp is not None:
            if not math.isfinite(stamp):
                return False
            if self._imu_stamp is not None and stamp <= self._imu_stamp:
                return False
        try:
            q = np.asarray(quat, dtype=float).reshape(4)
            w = np.asarray(gyro, dtype=float).reshape(3)
            f = np.asarray(accel, dtype=float).reshape(3)
        except (TypeError, ValueError):
            return False
        sq = float(q @ q)
        wmax = float(np.abs(w).max())
        fmax = float(np.abs(f).max())
        # NaN fails every comparison below, inf fails the bounds
        tol = self.cfg.imu_quat_norm_tol
        if not (1.0 - tol) ** 2 <= sq <= (1.0 + tol) ** 2:
            return False
        if not (wmax <= self.cfg.imu_gyro_max and fmax <= self.cfg.imu_accel_max):
            return False
        n = math.sqrt(sq)
        if stamp is not None:
            self._imu_stamp = stamp
        self._q_meas = q / n
        self._f_body = f - self.accel_bias
        self.omega = w - self.gyro_bias
        return True

    def update(self, dt: float, imu_ok: bool) -> None:
        """Complementary attitude filter: gyro integration pulled toward the IMU quaternion.

        The body rate (trapezoidal over the step) is integrated, then the estimate is turned
        a fraction dt / (``attitude_time_constant`` + dt) of the way to the measured
        quaternion (small-angle error, all three axes, so yaw follows the IMU's yaw too).
        White orientation noise of the IMU is thus averaged over about that time constant
        while the gyro's random walk over it stays far smaller. The first sample, and any
        sample more than ``attitude_reset_angle`` away from the estimate for
        ``attitude_reset_time``, is taken as it is (a shorter excursion is an outlier: the
        gyro carries the estimate and the sample is counted in ``attitude_outliers``); the
        gain starts at 1 / n for the n-th sample after that (a running mean) until it
        reaches its steady value. Without a good sample the last good rate is integrated.
        """
        if not imu_ok:
            if dt > 0.0:
                self.quat = quat_integrate(self.quat, self.omega, dt)
                self.R = quat_to_matrix(self.quat)
            return
        qm = self._q_meas
        tau = self.cfg.attitude_time_constant
        if self._omega_prev is None or tau <= 0.0:
            self.quat = qm.copy()
            self._att_samples = 1
        else:
            w0, x0, y0, z0 = self.quat.tolist()
            if dt > 0.0:  # q * exp(w dt / 2), w the mean rate over the step
                ox, oy, oz = (0.5 * (self._omega_prev + self.omega)).tolist()
                rate = math.sqrt(ox * ox + oy * oy + oz * oz)
                if rate * dt > 1e-12:
                    c = math.cos(0.5 * rate * dt)
                    sk = math.sin(0.5 * rate * dt) / rate
                    dx, dy, dz = ox * sk, oy * sk, oz * sk
                    w0, x0, y0, z0 = (w0 * c - x0 * dx - y0 * dy - z0 * dz,
                                      w0 * dx + x0 * c + y0 * dz - z0 * dy,
                                      w0 * dy - x0 * dz + y0 * c + z0 * dx,
                                      w0 * dz + x0 * dy - y0 * dx + z0 * c)
            w1, x1, y1, z1 = qm.tolist()
            # body-frame error q^-1 * qm
            ew = w0 * w1 + x0 * x1 + y0 * y1 + z0 * z1
            ex = w0 * x1 - x0 * w1 - y0 * z1 + z0 * y1
            ey = w0 * y1 + x0 * z1 - y0 * w1 - z0 * x1
            ez = w0 * z1 - x0 * y1 + y0 * x1 - z0 * w1
            if ew < 0.0:  # the shorter way round
                ew, ex, ey, ez = -ew, -ex, -ey, -ez
            half = math.sqrt(ex * ex + ey * ey + ez * ez)
            if 2.0 * math.atan2(half, ew) > self.cfg.attitude_reset_angle:
                # an outlier of the AHRS, not the truth: the gyro carries on; only a
                # disagreement that lasts attitude_reset_time re-initialises from it
                self._att_outlier_time += dt
                self.attitude_outliers += 1
                if self._att_outlier_time >= self.cfg.attitude_reset_time:
                    self.quat = qm.copy()
                    self._att_samples = 1
                    self._att_outlier_time = 0.0
                else:
                    self.quat = np.array((w0, x0, y0, z0))
            else:
                self._att_outlier_time = 0.0
                # q * (1, k e / 2): e ~ 2 (ex, ey, ez) is the error rotation vector; the
                # first samples are averaged with equal weights (k = 1 / n)
                self._att_samples += 1
                k = max(dt / (tau + dt), 1.0 / self._att_samples)
                dx, dy, dz = k * ex, k * ey, k * ez
                w, x, y, z = (w0 - x0 * dx - y0 * dy - z0 * dz,
                              x0 + w0 * dx + y0 * dz - z0 * dy,
                              y0 - x0 * dz + w0 * dy + z0 * dx,
                              z0 + x0 * dy - y0 * dx + w0 * dz)
                n = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
                self.quat = np.array((w * n, x * n, y * n, z * n))
        self._omega_prev = self.omega.copy()
        self.R = quat_to_matrix(self.quat)

    def _world_accel(self) -> np.ndarray:
        """World torso acceleration from the accepted specific force.

        With ``imu_position_body`` set, the centripetal part w x (w x r) is removed. The
        tangential part dw/dt x r is not: a finite-differenced gyro is too noisy (and steps
        in the rate blow it up), so mount the IMU near B.
        """
        f = self._f_body
        if self._r_imu.any():
            w = self.omega
            f = f - _cross(w, _cross(w, self._r_imu))
        return self.R @ f + self._gravity

    def acceleration(self, dt: float, imu_ok: bool) -> tuple[np.ndarray, float, bool]:
        """World acceleration for the prediction, its noise and the IMU fault flag.

        A rejected sample is replaced by the last good world acceleration for at most
        ``imu_max_hold_time``; after that the fault is set and the prediction gets zero
        acceleration with the large noise ``imu_fault_accel_noise`` (the legs carry the
        velocity). A step longer than ``imu_max_hold_time`` gets that noise too.
        """
        cfg = self.cfg
        imu_fault = False
        if imu_ok:
            self._imu_bad_time = 0.0
            acc_world = self._world_accel()
            self._acc_world_good = acc_world
            accel_noise = cfg.accel_noise
        else:
            self._imu_bad_time += dt
            if self._imu_bad_time <= cfg.imu_max_hold_time:
                acc_world = self._acc_world_good
                accel_noise = cfg.accel_noise
            else:
                imu_fault = True
                acc_world = np.zeros(3)
                accel_noise = cfg.imu_fault_accel_noise
        if dt > cfg.imu_max_hold_time:
            # samples were lost: one sample held over the gap says little about it
            accel_noise = max(accel_noise, cfg.imu_fault_accel_noise)
        return acc_world, accel_noise, imu_fault
