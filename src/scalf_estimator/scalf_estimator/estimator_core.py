"""Torso state estimator core of the SCalf stack (pure Python, no rclpy).

An 18-state linear Kalman filter (IMU prediction, leg-kinematics measurements, IMU only in
flight, slip detection, contact trust, an attitude filter on the gyro, terrain plane):

state x = [p (3), v (3), f_0 .. f_3 (4 x 3)], all in the world frame ``odom`` (REP-105):
p torso position (base_link origin B), v torso linear velocity, f_i foot i position.

The design (prediction, measurements, faults, slip, orientation, start-up, height above
ground and terrain) and what was measured on the way to it: docs/estimator.md. Parameters:
config/estimator.yaml (``EstimatorConfig``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_description.kinematics import LegKinematics

NUM_LEGS = 4
NUM_STATES = 18

# Bits of scalf_msgs/TorsoState.faults.
FAULT_NONE = 0
FAULT_IMU_DROPOUT = 1
FAULT_CONTACT = 2
FAULT_SLIP = 4

_P, _V = slice(0, 3), slice(3, 6)
# A touch-down point is interpolated between the last two foot estimates only if they are
# at most this far apart in time [s] (one tick at >= 200 Hz); else the newer one is taken.
_TOUCHDOWN_MIDPOINT_MAX_DT = 0.005


@dataclass
class EstimatorConfig:
    """Noise parameters and thresholds (see config/estimator.yaml for units and meaning)."""

    accel_noise: float = 0.02
    position_process_noise: float = 0.002
    foot_stance_process_noise: float = 0.01
    foot_stance_process_noise_z: float = 0.03
    foot_swing_process_noise: float = 10.0
    foot_position_meas_noise: float = 0.01
    foot_velocity_meas_noise: float = 0.1
    foot_velocity_meas_noise_z: float = 1.0
    foot_height_meas_noise: float = 0.2
    low_trust_inflation: float = 100.0
    stance_trust_min: float = 0.1
    touchdown_ramp_time: float = 0.02
    foothold_trust_min: float = 0.5
    foot_rolling: bool = True
    slip_detection: bool = True
    slip_velocity_noise: float = 0.05
    slip_chi2_gate: float = 16.27
    slip_clear_time: float = 0.02
    slip_reference_time_constant: float = 0.1
    height_gate: float = 0.1
    contact_fault_distance: float = 0.1
    imu_max_hold_time: float = 0.05
    imu_fault_accel_noise: float = 5.0
    imu_leg_mismatch_distance: float = 0.025
    imu_leg_mismatch_time_constant: float = 0.1
    imu_quat_norm_tol: float = 0.1
    imu_accel_max: float = 300.0
    imu_gyro_max: float = 40.0
    gyro_bias: Sequence[float] = (0.0, 0.0, 0.0)
    accel_bias: Sequence[float] = (0.0, 0.0, 0.0)
    imu_position_body: Sequence[float] = (0.0, 0.0, 0.0)
    attitude_time_constant: float = 0.2
    attitude_reset_angle: float = 0.2
    attitude_reset_time: float = 0.2
    min_stance_feet_ready: int = 2
    ground_height_init: float = 0.0
    initial_velocity_std: float = 0.5
    startup_velocity_time_constant: float = 0.5
    initial_position_std: float = 0.001
    ground_blend_time: float = 0.02
    terrain_time_constant: float = 0.1
    terrain_prior_weight: float = 0.001
    terrain_roll_prior_ratio: float = 10.0
    dt_max: float = 0.2

    def __post_init__(self) -> None:
        """Store the 3-vectors as tuples of floats (a params file gives lists)."""
        for name in ("gyro_bias", "accel_bias", "imu_position_body"):
            vec = tuple(float(x) for x in getattr(self, name))
            if len(vec) != 3:
                raise ValueError(f"{name} must have 3 entries, got {vec}")
            setattr(self, name, vec)

    @classmethod
    def from_dict(cls, values: Mapping[str, Any]) -> "EstimatorConfig":
        """Build from a mapping (e.g. ``ros__parameters``); unknown keys raise ValueError."""
        known = {f.name for f in fields(cls)}
        unknown = set(values) - known
        if unknown:
            raise ValueError(f"unknown estimator parameters: {sorted(unknown)}")
        return cls(**dict(values))


def default_config_path() -> Path:
    """Path of the package's ``config/estimator.yaml`` (installed share or source tree)."""
    from scalf_description.params import package_config

    return package_config("scalf_estimator", "estimator.yaml", __file__)


def load_estimator_config(path: str | Path | None = None) -> EstimatorConfig:
    """Read an estimator ROS 2 params file (``/**: ros__parameters:``) into a config."""
    import yaml

    with open(path or default_config_path(), encoding="utf-8") as stream:
        doc = yaml.safe_load(stream)
    for node in doc.values():
        if isinstance(node, dict) and "ros__parameters" in node:
            return EstimatorConfig.from_dict(node["ros__parameters"])
    raise ValueError(f"{path}: no ros__parameters section")


@dataclass
class EstimatorOutput:
    """One estimate. World = ``odom``, body = ``base_link``; SI units."""

    t: float
    ready: bool
    position: np.ndarray  # torso position, world [m]
    velocity_world: np.ndarray  # torso linear velocity, world [m/s]
    velocity_body: np.ndarray  # torso linear velocity, body [m/s]
    quat_wxyz: np.ndarray  # orientation body -> world (w, x, y, z)
    angular_velocity_body: np.ndarray  # [rad/s]
    height_above_ground: float  # torso z minus the ground plane height under it [m]
    ground_height: float  # ground plane height under the torso, world z [m]
    terrain_pitch: float  # virtual slope pitch, yaw frame, filtered; uphill < 0 [rad]
    terrain_roll: float  # virtual slope roll, yaw frame, filtered [rad]
    stance: np.ndarray  # (4,) bool: feet used as stance measurements
    trust: np.ndarray  # (4,) effective contact trust used [0..1]
    slipping: np.ndarray  # (4,) bool: stance foot flagged slipping, de-weighted
    contact_fault: np.ndarray  # (4,) bool: contact claimed but foot far above the ground
    foot_position_world: np.ndarray  # (4, 3) [m]
    foot_velocity_world: np.ndarray  # (4, 3) kinematic foot velocity estimate [m/s]
    position_covariance: np.ndarray  # (3, 3) [m^2]
    velocity_covariance: np.ndarray  # (3, 3) world [m^2/s^2]
    imu_dropout: bool  # this IMU sample was rejected (holding the last good one)
    imu_fault: bool  # IMU rejected for longer than imu_max_hold_time
    joint_fault: bool  # joint sample not finite: leg measurements skipped
    faults: int = field(default=FAULT_NONE)  # bitmask of scalf_msgs/TorsoState FAULT_*
    imu_leg_mismatch: bool = False  # legs and IMU disagree beyond a foot's compression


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


class EstimatorCore:
    """18-state torso/feet Kalman filter; call :meth:`update` once per control tick."""

    def __init__(self, robot_params: Any, config: EstimatorConfig | Mapping | None = None):
        """Take the robot parameters (for the leg kinematics) and an estimator config."""
        if config is None:
            config = EstimatorConfig()
        elif not isinstance(config, EstimatorConfig):
            config = EstimatorConfig.from_dict(config)
        self.cfg = config
        self.kin = LegKinematics(robot_params)
        self._hips = [tuple(float(v) for v in h) for h in self.kin.hip_positions]
        self._side_l0 = [s * self.kin.l0 for s in self.kin.side]
        self._h_full = _build_h_full()
        self._mask28 = np.ones(28, dtype=bool)
        lam = config.terrain_prior_weight
        self._terrain_lambda = np.diag([lam, lam * config.terrain_roll_prior_ratio])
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
        self._gravity = np.array([0.0, 0.0, -float(robot_params.gravity)])
        self._foot_radius = float(robot_params.foot_radius)
        self._r_imu = np.asarray(config.imu_position_body, dtype=float).reshape(3)
        self.gyro_bias = np.asarray(config.gyro_bias, dtype=float).reshape(3).copy()
        self.accel_bias = np.asarray(config.accel_bias, dtype=float).reshape(3).copy()
        self.reset()

    # ------------------------------------------------------------------ set-up
    def reset(self, initial_xy: Sequence[float] = (0.0, 0.0),
              ground_height: float | None = None) -> None:
        """Forget everything; re-initialise at the next contact of enough feet.

        The torso is then placed at ``initial_xy`` with z such that the stance feet touch
        flat ground at ``ground_height`` (default ``config.ground_height_init``). The IMU
        bias set by :meth:`set_imu_bias` is kept.
        """
        self._init_xy = np.asarray(initial_xy, dtype=float).reshape(2).copy()
        self._init_ground = (self.cfg.ground_height_init if ground_height is None
                             else float(ground_height))
        self.ready = False
        self.x = np.zeros(NUM_STATES)
        self.P = np.eye(NUM_STATES)
        self.t_last: float | None = None
        # IMU memory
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
        self._v_startup = np.zeros(3)  # leaky IMU velocity integral before ready
        self._mismatch = np.zeros(3)  # leaky integral of legs' minus predicted velocity
        self._ground_offset = 0.0  # output ground minus plane surface, decays to 0 [m]
        self._startup_imu_seen = False
        # contacts
        self._stance_time = np.zeros(NUM_LEGS)
        self.slipping = np.zeros(NUM_LEGS, dtype=bool)
        self._slip_ok_time = np.zeros(NUM_LEGS)
        self._v_ref = np.zeros(3)
        self._anchor = np.zeros((NUM_LEGS, 3))  # foot position when its stance began
        self._anchor_valid = np.zeros(NUM_LEGS, dtype=bool)
        self._was_contact = np.zeros(NUM_LEGS, dtype=bool)
        self._foot_prev = np.zeros((NUM_LEGS, 3))  # foot estimates of the previous tick
        self._touchdown = np.zeros((NUM_LEGS, 3))  # estimated touch-down point this stance
        self._touchdown_open = np.zeros(NUM_LEGS, dtype=bool)  # not yet made a foothold
        # terrain: footholds (world) and plane z = h + g . (xy - c)
        self.footholds = np.zeros((NUM_LEGS, 3))
        self.foothold_valid = np.zeros(NUM_LEGS, dtype=bool)
        self._plane_c = np.zeros(3)  # plane point (x, y, z)
        self._plane_g_raw = np.zeros(2)  # world gradient dz/dx, dz/dy (last fit)
        self._plane_g = np.zeros(2)  # low-pass filtered gradient
        self._plane_valid = False

    def set_imu_bias(self, gyro_bias: Sequence[float] | None = None,
                     accel_bias: Sequence[float] | None = None) -> None:
        """Hook for an external bias estimate (body frame, rad/s and m/s^2)."""
        if gyro_bias is not None:
            self.gyro_bias = np.asarray(gyro_bias, dtype=float).reshape(3).copy()
        if accel_bias is not None:
            self.accel_bias = np.asarray(accel_bias, dtype=float).reshape(3).copy()

    # ------------------------------------------------------------------ helpers
    def _accept_imu(self, quat: Any, gyro: Any, accel: Any, stamp: float | None) -> bool:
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

    def _update_attitude(self, dt: float, imu_ok: bool) -> None:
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

    def _leg_measurements(self, q12: np.ndarray, qd12: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """World relative foot positions R p_b (4, 3) and body velocities -R(Jqd+w x p_b).

        The leg kinematics of ``LegKinematics.foot_in_body`` / ``jacobian`` (same lengths
        and signs, checked against them by a unit test), written out in floats: on 3-vectors
        numpy's per-call overhead was half of the whole update.
        """
        kin = self.kin
        l1, l2 = kin.l1, kin.l2
        wx, wy, wz = self.omega.tolist()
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
        rt = self.R.T
        return np.array(rel) @ rt, -(np.array(vel) @ rt)

    def _rolling_velocity(self, q12: np.ndarray, qd12: np.ndarray) -> np.ndarray:
        """World velocity (4, 3) of each foot centre when its sphere rolls without slipping.

        The shank turns at w = w_body + qd_roll x + (qd_pitch + qd_knee) R_x(q_roll) y (body
        frame); the contact point r n below the centre (n: the ground plane's normal) is at
        rest, so the centre moves at R w x r n.
        """
        gx, gy = self._plane_g_raw.tolist() if self._plane_valid else (0.0, 0.0)
        k = self._foot_radius / math.sqrt(1.0 + gx * gx + gy * gy)
        nx, ny, nz = -gx * k, -gy * k, k
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = self.R.tolist()
        wbx, wby, wbz = self.omega.tolist()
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

    def _ground_at(self, xy: np.ndarray) -> float:
        """Height of the foot-centre plane (last fit, unfiltered) at world (x, y)."""
        return float(self._plane_c[2] + self._plane_g_raw @ (xy - self._plane_c[:2]))

    def _surface_at(self, xy: np.ndarray) -> float:
        """Ground surface height at (x, y): foot-centre plane minus the foot radius."""
        g = self._plane_g_raw
        return self._ground_at(xy) - self._foot_radius * math.sqrt(1.0 + float(g @ g))

    def _fit_plane(self, dt: float) -> None:
        """Fit z = h + g.(xy - c) to the footholds, with a ridge prior g ~ filtered gradient.

        The prior is set in the yaw-aligned frame and is stiffer across (roll) than along
        (pitch) the heading, so two diagonal stance feet give the pitch of the line through
        the front and the hind foot at the current roll estimate.
        """
        valid = self.foothold_valid
        if not valid.any():
            return
        pts = self.footholds[valid]
        c = pts.sum(axis=0) / pts.shape[0]
        yaw = math.atan2(self.R[1, 0], self.R[0, 0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        rot = np.array([[cy, sy], [-sy, cy]])
        d = (pts[:, :2] - c[:2]) @ rot.T  # yaw-frame offsets
        lam_m = self._terrain_lambda
        prior = rot @ self._plane_g if self._plane_valid else np.zeros(2)
        a = d.T @ d + lam_m
        b = d.T @ (pts[:, 2] - c[2]) + lam_m @ prior
        det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]  # > 0: a is SPD (ridge)
        g = np.array([a[1, 1] * b[0] - a[0, 1] * b[1], a[0, 0] * b[1] - a[1, 0] * b[0]]) / det
        self._plane_g_raw = rot.T @ g
        self._plane_c = c
        if not self._plane_valid:
            self._plane_g = self._plane_g_raw.copy()
            self._plane_valid = True
        else:
            alpha = dt / (self.cfg.terrain_time_constant + dt) if dt > 0.0 else 0.0
            self._plane_g += alpha * (self._plane_g_raw - self._plane_g)

    def _terrain_angles(self) -> tuple[float, float]:
        """Pitch and roll of the filtered ground plane in the yaw-aligned frame."""
        yaw = math.atan2(self.R[1, 0], self.R[0, 0])
        cy, sy = math.cos(yaw), math.sin(yaw)
        gx, gy = self._plane_g
        slope_fwd = cy * gx + sy * gy
        slope_left = -sy * gx + cy * gy
        pitch = -math.atan(slope_fwd)
        roll = math.atan(slope_left * math.cos(pitch))
        return pitch, roll

    def _detect_slip(self, vel: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """Flag the stance feet whose velocity disagrees with the other stance feet.

        ``vel`` are the torso velocities implied by each leg (foot assumed fixed). While two
        or more candidates remain and one of them fails the chi-square gate against the
        leave-one-out mean of the others, the failing foot furthest from the IMU-propagated
        reference velocity is flagged and removed. The test between feet is not biased by
        how far a slip has already dragged the torso estimate; the reference breaks ties.
        """
        cfg = self.cfg
        out = np.zeros(NUM_LEGS, dtype=bool)
        left = cand.copy()
        var = cfg.slip_velocity_noise ** 2
        while left.sum() >= 2:
            idx = np.flatnonzero(left)
            m = idx.size
            v = vel[idx]
            dev = v - (v.sum(axis=0) - v) / (m - 1)
            chi2 = np.einsum("ij,ij->i", dev, dev) / (var * (1.0 + 1.0 / (m - 1)))
            bad = chi2 > cfg.slip_chi2_gate
            if not bad.any():
                break
            e_ref = v - self._v_ref
            score = np.where(bad, np.einsum("ij,ij->i", e_ref, e_ref), -1.0)
            j = idx[int(np.argmax(score))]
            out[j] = True
            left[j] = False
        return out

    def _initialise(self, rel: np.ndarray, stance: np.ndarray) -> None:
        """Place torso and feet at the first multi-foot contact, v from the IMU."""
        z = self._init_ground + self._foot_radius - float(rel[stance, 2].mean())
        p = np.array([self._init_xy[0], self._init_xy[1], z])
        self.x[:] = 0.0
        self.x[_P] = p
        self.x[_V] = self._v_startup
        self.x[6:] = (p + rel).reshape(12)
        var = np.full(NUM_STATES, self.cfg.foot_position_meas_noise ** 2)
        var[_P] = self.cfg.initial_position_std ** 2
        var[_V] = self.cfg.initial_velocity_std ** 2
        self.P = np.diag(var)
        self._v_ref = self.x[_V].copy()
        self.footholds[:] = self.x[6:].reshape(4, 3)
        self.foothold_valid[:] = stance
        self._was_contact = stance.copy()
        self._foot_prev = self.footholds.copy()
        self._touchdown_open[:] = False
        self._plane_valid = False
        self._fit_plane(0.0)
        self.ready = True

    # ------------------------------------------------------------------ main step
    def update(self, t: float, dt: float, imu_quat_wxyz: Any, gyro: Any, accel: Any,
               joint_q12: Any, joint_qd12: Any, contact_flags4: Any,
               contact_trust4: Any = None, imu_stamp: float | None = None) -> EstimatorOutput:
        """Run one predict/correct cycle and return the estimate.

        ``accel`` is the accelerometer's specific force in the body frame (free fall: 0,
        at rest: +g up). ``contact_trust4`` overrides the contact flags as a per-leg contact
        probability in [0, 1]. ``imu_stamp`` (optional) rejects IMU samples that are not
        newer than the last accepted one; an IMU argument of ``None`` means "no new sample".
        """
        cfg = self.cfg
        t = float(t)
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            dt = t - self.t_last if self.t_last is not None else 0.0
            if not math.isfinite(dt) or dt < 0.0:
                dt = 0.0
        dt = min(dt, cfg.dt_max)
        self.t_last = t

        # --- IMU
        imu_ok = self._accept_imu(imu_quat_wxyz, gyro, accel, imu_stamp)
        imu_fault = False
        self._update_attitude(dt, imu_ok)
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

        # --- joints
        try:
            q12 = np.asarray(joint_q12, dtype=float).reshape(12)
            qd12 = np.asarray(joint_qd12, dtype=float).reshape(12)
            joint_ok = bool(np.isfinite(q12).all() and np.isfinite(qd12).all())
        except (TypeError, ValueError):  # None or a wrong shape
            q12 = qd12 = np.zeros(12)
            joint_ok = False

        # --- contact trust with ramp-in after touch-down
        flags = np.asarray(contact_flags4, dtype=bool).reshape(4)
        if contact_trust4 is None:
            trust_in = flags.astype(float)
        else:
            trust_in = np.nan_to_num(np.asarray(contact_trust4, dtype=float).reshape(4))
            trust_in = np.clip(trust_in, 0.0, 1.0)
        in_contact = trust_in >= cfg.stance_trust_min
        self._stance_time = np.where(in_contact, self._stance_time + dt, 0.0)
        if cfg.touchdown_ramp_time > 0.0:
            ramp = np.clip(self._stance_time / cfg.touchdown_ramp_time, 0.0, 1.0)
            # the first stance sample already counts a little
            ramp = np.where(in_contact, np.maximum(ramp, 1e-3), 0.0)
        else:
            ramp = in_contact.astype(float)
        trust = trust_in * ramp

        # --- start-up
        if not self.ready:
            tau_v = cfg.startup_velocity_time_constant
            if imu_ok and tau_v > 0.0:
                if self._startup_imu_seen:
                    self._v_startup = (self._v_startup + acc_world * dt) * (tau_v / (tau_v + dt))
                self._startup_imu_seen = True
            if imu_ok and joint_ok and int(in_contact.sum()) >= cfg.min_stance_feet_ready:
                rel, _ = self._leg_measurements(q12, qd12)
                self._initialise(rel, in_contact)
                dt = 0.0  # the state is of this instant: correct only
            else:
                return self._output(t, False, np.zeros(4, dtype=bool), trust, np.zeros((4, 3)),
                                    not imu_ok, imu_fault, not joint_ok,
                                    np.zeros(4, dtype=bool))

        # --- predict
        x, P = self.x, self.P
        x[_P] += x[_V] * dt + 0.5 * dt * dt * acc_world
        x[_V] += acc_world * dt
        self._v_ref += acc_world * dt
        if dt > 0.0:
            P[0:3, :] += dt * P[3:6, :]
            P[:, 0:3] += dt * P[:, 3:6]
            qa = accel_noise ** 2
            pflat = P.reshape(-1)  # a view: P is C-contiguous
            pflat[self._flat_pp] += qa * dt ** 3 / 3.0 + cfg.position_process_noise ** 2 * dt
            pflat[self._flat_vv] += qa * dt
            pflat[self._flat_pv] += qa * dt ** 2 / 2.0

        slipping_now = np.zeros(NUM_LEGS, dtype=bool)
        contact_fault = np.zeros(NUM_LEGS, dtype=bool)
        foot_vel = np.zeros((NUM_LEGS, 3))
        stance = in_contact.copy()
        v_roll = None
        if joint_ok:
            rel, vel_c = self._leg_measurements(q12, qd12)
            foot_vel = x[_V] - vel_c  # kinematic world foot velocity, with the predicted v
            vel = vel_c
            if cfg.foot_rolling and self._foot_radius > 0.0:
                # the foot sphere rolls on the ground: its centre moves at w_shank x r n
                v_roll = self._rolling_velocity(q12, qd12)
                vel = vel_c + v_roll
            # --- slip gate (feet past their touch-down ramp)
            if cfg.slip_detection:
                slipping_now = self._detect_slip(vel, stance & (ramp >= 1.0))
                self._slip_ok_time = np.where(slipping_now, 0.0, self._slip_ok_time + dt)
                self.slipping = stance & (
                    slipping_now | (self.slipping & (self._slip_ok_time < cfg.slip_clear_time))
                )
            else:
                self.slipping[:] = False
            stance = stance & ~self.slipping
        else:
            self.slipping &= in_contact
            stance = stance & ~self.slipping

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

        tau_b = cfg.ground_blend_time  # the blended-in ground step decays
        self._ground_offset *= tau_b / (tau_b + dt) if tau_b > 0.0 else 0.0

        # --- foot process model (after the slip decision, so a slipping foot floats free):
        # a stance foot's centre moves as its sphere rolls
        if v_roll is not None and dt > 0.0:
            x[6:] += (v_roll * stance[:, None]).reshape(12) * dt
        inflate = 1.0 + (1.0 - trust) * cfg.low_trust_inflation
        if dt > 0.0:
            q_st = np.outer(inflate * dt, self._q_foot_stance)
            q_foot = np.where(stance[:, None], q_st, cfg.foot_swing_process_noise ** 2 * dt)
            P.reshape(-1)[self._flat_ff] += q_foot.reshape(12)

        # --- correct
        if joint_ok:
            feet = x[6:].reshape(4, 3)
            ground = self._plane_c[2] + (feet[:, :2] - self._plane_c[:2]) @ self._plane_g_raw
            # contact fault: claimed contact, but the foot left its touch-down point
            anchored = in_contact & self._anchor_valid
            moved = feet - self._anchor
            contact_fault = anchored & (
                np.einsum("ij,ij->i", moved, moved) > cfg.contact_fault_distance ** 2)
            use_h = (stance & ~contact_fault & self._plane_valid
                     & (np.abs(feet[:, 2] - ground) <= cfg.height_gate))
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

            # --- touch-down anchors, footholds and terrain plane
            new = stance & (ramp >= 1.0) & ~self._anchor_valid
            self._anchor[new] = x[6:].reshape(4, 3)[new]
            self._anchor_valid |= new
            # a foothold is where the foot touched down: midway between its last estimate
            # before the contact and its first in contact (a hard landing sinks the foot
            # into a compliant ground within a tick); it is taken for the plane once the
            # contact is trusted, and kept for the rest of the stance, so the foot's
            # compression under load and its rebound before lift-off do not move the ground
            feet_now = x[6:].reshape(4, 3)
            td = in_contact & ~self._was_contact
            if td.any():
                if dt <= _TOUCHDOWN_MIDPOINT_MAX_DT:
                    self._touchdown[td] = 0.5 * (self._foot_prev[td] + feet_now[td])
                else:  # samples were lost: the last estimate is too old to interpolate
                    self._touchdown[td] = feet_now[td]
                self._touchdown_open |= td
            hold = (self._touchdown_open & stance & ~contact_fault
                    & (trust >= cfg.foothold_trust_min))
            new_foothold = bool(hold.any())
            if new_foothold:
                self.footholds[hold] = self._touchdown[hold]
                self.foothold_valid |= hold
                self._touchdown_open &= ~hold
            self._touchdown_open &= in_contact
            self._was_contact = in_contact.copy()
            self._foot_prev = feet_now.copy()
            # a new foothold moves the ground under the torso in a step (after a flight, by
            # the drift of the torso estimate in the air): blend it in
            before = self._surface_at(x[0:2]) if new_foothold and self._plane_valid else None
            self._fit_plane(dt)
            if before is not None:
                self._ground_offset += before - self._surface_at(x[0:2])
            foot_vel = x[_V] - vel_c
        self._anchor_valid &= in_contact
        alpha = dt / (cfg.slip_reference_time_constant + dt)
        self._v_ref += alpha * (x[_V] - self._v_ref)

        return self._output(t, True, stance, trust, foot_vel, not imu_ok, imu_fault,
                            not joint_ok, contact_fault, mismatch)

    def _output(self, t: float, ready: bool, stance: np.ndarray, trust: np.ndarray,
                foot_vel: np.ndarray, imu_dropout: bool, imu_fault: bool, joint_fault: bool,
                contact_fault: np.ndarray, mismatch: bool = False) -> EstimatorOutput:
        """Assemble the output dataclass from the current state."""
        x = self.x
        if ready:
            pos = x[_P].copy()
            vel = x[_V].copy()
            ground = (self._surface_at(pos[:2]) + self._ground_offset if self._plane_valid
                      else self._init_ground)
            pitch, roll = self._terrain_angles()
            pcov = self.P[0:3, 0:3].copy()
            vcov = self.P[3:6, 3:6].copy()
        else:
            pos = np.array([self._init_xy[0], self._init_xy[1], self._init_ground])
            vel = np.zeros(3)
            ground, pitch, roll = self._init_ground, 0.0, 0.0
            pcov = np.eye(3) * 1e6
            vcov = np.eye(3) * 1e6
        slipping = self.slipping.copy() if ready else np.zeros(NUM_LEGS, dtype=bool)
        faults = FAULT_NONE
        if imu_dropout or imu_fault:
            faults |= FAULT_IMU_DROPOUT
        if contact_fault.any():
            faults |= FAULT_CONTACT
        if slipping.any():
            faults |= FAULT_SLIP
        return EstimatorOutput(
            t=t,
            ready=ready,
            position=pos,
            velocity_world=vel,
            velocity_body=self.R.T @ vel,
            quat_wxyz=self.quat.copy(),
            angular_velocity_body=self.omega.copy(),
            height_above_ground=float(pos[2] - ground),
            ground_height=float(ground),
            terrain_pitch=pitch,
            terrain_roll=roll,
            stance=np.asarray(stance, dtype=bool).copy(),
            trust=np.asarray(trust, dtype=float).copy(),
            slipping=slipping,
            contact_fault=np.asarray(contact_fault, dtype=bool).copy(),
            foot_position_world=x[6:].reshape(4, 3).copy(),
            foot_velocity_world=np.asarray(foot_vel, dtype=float).copy(),
            position_covariance=pcov,
            velocity_covariance=vcov,
            imu_dropout=imu_dropout,
            imu_fault=imu_fault,
            joint_fault=joint_fault,
            faults=faults,
            imu_leg_mismatch=mismatch,
        )


def contact_trust(force_z4: Any, contact4: Any, f_low: float, f_high: float,
                  planned_stance4: Any = None, swing_trust: float = 0.3,
                  out: np.ndarray | None = None) -> np.ndarray:
    """Per-foot contact trust in [0, 1] from the measured normal load and the gait plan.

    A contact that carries less than `f_low` [N] is no foothold (the foot is lifting or
    touching down), full trust above `f_high`, linear in between; a contact the gait plans as
    swing is capped at `swing_trust`. Shared by the node and the in-process harness.
    """
    fz = np.asarray(force_z4, dtype=float)
    trust = out if out is not None else np.empty(4)
    np.clip((fz - f_low) / max(f_high - f_low, 1e-9), 0.0, 1.0, out=trust)
    trust *= np.asarray(contact4, dtype=bool)
    if planned_stance4 is not None:
        planned = np.asarray(planned_stance4, dtype=bool)
        np.minimum(trust, np.where(planned, 1.0, swing_trust), out=trust)
    return trust


def contact_flag_mismatch(force4: Any, contact4: Any, min_load: float,
                          full_load: float) -> np.ndarray:
    """Per foot (4,) bool: the contact flag disagrees with the measured load (a flag with
    less than `min_load` [N] of normal load, or no flag under more than `full_load`): the
    sensor is faulty. `force4` is (4, 3) [N]. The trust already needs both (contact_trust),
    so such a foot is no foothold; this only names the fault (FAULT_CONTACT).

    The sim's flag is |force| > 1 N and friction is at most mu f_z, so a true reading has
    f_z > 1 / sqrt(1 + mu^2) (0.78 N at mu 0.8) with the flag and f_z <= 1 N without it."""
    f = np.asarray(force4, dtype=float).reshape(4, 3)
    c = np.asarray(contact4, dtype=bool).reshape(4)
    return (c & (f[:, 2] < min_load)) | (~c & (f[:, 2] > full_load))


class ContactDebounce:
    """A contact counts once it has lasted `ticks` consecutive samples.

    A swing foot that scuffs the ground flickers in and out of contact while it moves at
    ground speed; trusting it as a foothold pulls the velocity estimate toward zero
    (docs/estimator.md). A real touch-down only starts counting a few ms later. Shared by
    the node and the in-process harness.
    """

    def __init__(self, ticks: int) -> None:
        self.ticks = max(1, int(ticks))
        self._count = np.zeros(4, dtype=int)

    def update(self, contact4: Any) -> np.ndarray:
        """Debounced contact flags (4,) bool for this sample."""
        c = np.asarray(contact4, dtype=bool)
        self._count = np.where(c, self._count + 1, 0)
        return self._count >= self.ticks
