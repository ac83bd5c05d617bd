"""Torso state estimator core of the SCalf stack (pure Python, no rclpy).

An 18-state linear Kalman filter (IMU prediction, leg-kinematics measurements, IMU only in
flight, slip detection, contact trust, an attitude filter on the gyro, terrain plane):

state x = [p (3), v (3), f_0 .. f_3 (4 x 3)], all in the world frame ``odom`` (REP-105):
p torso position (base_link origin B), v torso linear velocity, f_i foot i position.

``EstimatorCore`` is the facade: it checks the inputs of a tick, owns the start-up, and
steps its parts in a fixed order: `attitude.ImuAttitude` (IMU sample, attitude, world
acceleration), `contacts.ContactTracker` (trust ramp-in, anchors, contact fault),
`kalman.TorsoFeetKf` (prediction, IMU-against-legs check, foot process, correction),
`leg_odometry.LegOdometry` (the legs' measurements), `contacts.SlipDetector` (slip gate)
and `terrain.TerrainPlane` (footholds, ground plane, terrain angles). The parameters are in
`estimator_config`, the output type and fault bits in `estimator_types`.

The design (prediction, measurements, faults, slip, orientation, start-up, height above
ground and terrain) and what was measured on the way to it: docs/estimator.md. Parameters:
config/estimator.yaml (``EstimatorConfig``).
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_estimator.attitude import ImuAttitude
from scalf_estimator.contacts import ContactTracker, SlipDetector
from scalf_estimator.estimator_config import EstimatorConfig
from scalf_estimator.estimator_types import (
    FAULT_CONTACT, FAULT_IMU_DROPOUT, FAULT_NONE, FAULT_SLIP, NUM_LEGS, EstimatorOutput)
from scalf_estimator.kalman import _P, _V, TorsoFeetKf
from scalf_estimator.leg_odometry import LegOdometry
from scalf_estimator.terrain import TerrainPlane


class EstimatorCore:
    """18-state torso/feet Kalman filter; call :meth:`update` once per control tick."""

    def __init__(self, robot_params: Any, config: EstimatorConfig | Mapping | None = None):
        """Take the robot parameters (for the leg kinematics) and an estimator config."""
        if config is None:
            config = EstimatorConfig()
        elif not isinstance(config, EstimatorConfig):
            config = EstimatorConfig.from_dict(config)
        self.cfg = config
        self._legs = LegOdometry(robot_params)
        self.kin = self._legs.kin
        self._foot_radius = float(robot_params.foot_radius)
        self._att = ImuAttitude(config, robot_params.gravity)
        self._contacts = ContactTracker(config)
        self._slip = SlipDetector(config)
        self._kf = TorsoFeetKf(config)
        self._terrain = TerrainPlane(config, self._foot_radius)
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
        self.t_last: float | None = None
        self._v_startup = np.zeros(3)  # leaky IMU velocity integral before ready
        self._startup_imu_seen = False
        self._roll_dz = np.zeros(NUM_LEGS)  # rolling foot centres' rise since the foothold
        self._slipped = np.zeros(NUM_LEGS, dtype=bool)  # flagged slipping in this contact
        self._kf.reset()
        self._att.reset()
        self._contacts.reset()
        self._slip.reset()
        self._terrain.reset()

    def set_imu_bias(self, gyro_bias: Sequence[float] | None = None,
                     accel_bias: Sequence[float] | None = None) -> None:
        """Hook for an external bias estimate (body frame, rad/s and m/s^2)."""
        self._att.set_bias(gyro_bias, accel_bias)

    # ------------------------------------------------------------------ state
    @property
    def x(self) -> np.ndarray:
        """Filter state (18,): p, v, f_0 .. f_3 (world)."""
        return self._kf.x

    @property
    def quat(self) -> np.ndarray:
        """Orientation body -> world (w, x, y, z)."""
        return self._att.quat

    @quat.setter
    def quat(self, value: np.ndarray) -> None:
        self._att.quat = value

    @property
    def R(self) -> np.ndarray:
        """Rotation matrix body -> world."""
        return self._att.R

    @R.setter
    def R(self, value: np.ndarray) -> None:
        self._att.R = value

    @property
    def omega(self) -> np.ndarray:
        """Body angular velocity (gyro minus bias) [rad/s]."""
        return self._att.omega

    @omega.setter
    def omega(self, value: np.ndarray) -> None:
        self._att.omega = value

    @property
    def attitude_outliers(self) -> int:
        """IMU quaternions rejected as outliers (count)."""
        return self._att.attitude_outliers

    @property
    def gyro_bias(self) -> np.ndarray:
        """Gyro bias subtracted from the samples (body) [rad/s]."""
        return self._att.gyro_bias

    @property
    def accel_bias(self) -> np.ndarray:
        """Accelerometer bias subtracted from the samples (body) [m/s^2]."""
        return self._att.accel_bias

    @property
    def slipping(self) -> np.ndarray:
        """(4,) bool: stance feet flagged slipping."""
        return self._slip.slipping

    # ------------------------------------------------------------------ helpers
    def _leg_measurements(self, q12: np.ndarray, qd12: np.ndarray
                          ) -> tuple[np.ndarray, np.ndarray]:
        """World relative foot positions R p_b (4, 3) and body velocities -R(Jqd+w x p_b),
        at the current attitude and body rate."""
        return self._legs.measurements(q12, qd12, self._att.R, self._att.omega)

    def _initialise(self, rel: np.ndarray, stance: np.ndarray) -> None:
        """Place torso and feet at the first multi-foot contact, v from the IMU."""
        z = self._init_ground + self._foot_radius - float(rel[stance, 2].mean())
        p = np.array([self._init_xy[0], self._init_xy[1], z])
        self._kf.initialise(p, self._v_startup, rel)
        self._slip.start(self._kf.x[_V])
        self._terrain.start(self._kf.x[6:].reshape(4, 3), stance, self._att.R)
        self.ready = True

    @staticmethod
    def _raw_flags(contact_raw4: Any) -> np.ndarray | None:
        """The sensor's flags as a (4,) bool array, or None when not given or not four."""
        if contact_raw4 is None:
            return None
        try:
            return np.asarray(contact_raw4, dtype=bool).reshape(4)
        except (TypeError, ValueError):
            return None

    # ------------------------------------------------------------------ main step
    def update(self, t: float, dt: float, imu_quat_wxyz: Any, gyro: Any, accel: Any,
               joint_q12: Any, joint_qd12: Any, contact_flags4: Any,
               contact_trust4: Any = None, imu_stamp: float | None = None,
               contact_raw4: Any = None) -> EstimatorOutput:
        """Run one predict/correct cycle and return the estimate.

        ``accel`` is the accelerometer's specific force in the body frame (free fall: 0,
        at rest: +g up). ``contact_trust4`` overrides the contact flags as a per-leg contact
        probability in [0, 1]. ``imu_stamp`` (optional) rejects IMU samples that are not
        newer than the last accepted one; an IMU argument of ``None`` means "no new sample".
        ``contact_raw4`` (optional) are the contact sensor's flags before the caller's
        debounce: a foothold is placed where they rose (None: where ``contact_flags4`` did).
        """
        cfg = self.cfg
        att, contacts, slip, kf, terrain = (
            self._att, self._contacts, self._slip, self._kf, self._terrain)
        t = float(t)
        dt = float(dt)
        if not math.isfinite(dt) or dt <= 0.0:
            dt = t - self.t_last if self.t_last is not None else 0.0
            if not math.isfinite(dt) or dt < 0.0:
                dt = 0.0
        dt = min(dt, cfg.dt_max)
        self.t_last = t

        # --- IMU
        imu_ok = att.accept(imu_quat_wxyz, gyro, accel, imu_stamp)
        att.update(dt, imu_ok)
        acc_world, accel_noise, imu_fault = att.acceleration(dt, imu_ok)

        # --- joints
        try:
            q12 = np.asarray(joint_q12, dtype=float).reshape(12)
            qd12 = np.asarray(joint_qd12, dtype=float).reshape(12)
            joint_ok = bool(np.isfinite(q12).all() and np.isfinite(qd12).all())
        except (TypeError, ValueError):  # None or a wrong shape
            q12 = qd12 = np.zeros(12)
            joint_ok = False

        # --- contact trust with ramp-in after touch-down
        in_contact, ramp, trust = contacts.trust(contact_flags4, contact_trust4, dt)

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
        x = kf.x
        kf.predict_state(acc_world, dt)
        slip.propagate(acc_world, dt)
        kf.predict_covariance(accel_noise, dt)
        # a foot that has just lifted off left the ground at the height of its touch-down
        # point (plus its sphere's rolling): the compression is gone (docs/estimator.md)
        # (not a foot that slipped: it may have slid down a slope)
        lifted = terrain.foothold_in_stance & ~in_contact & ~self._slipped
        if cfg.foot_liftoff_height_meas_noise > 0.0 and lifted.any():
            kf.anchor_heights(lifted, terrain.footholds[:, 2] + self._roll_dz,
                              cfg.foot_liftoff_height_meas_noise)
        terrain.foothold_in_stance &= in_contact  # once per lift-off
        self._slipped &= in_contact

        contact_fault = np.zeros(NUM_LEGS, dtype=bool)
        foot_vel = np.zeros((NUM_LEGS, 3))
        stance = in_contact.copy()
        v_roll = None
        vel = None
        if joint_ok:
            rel, vel_c = self._leg_measurements(q12, qd12)
            foot_vel = x[_V] - vel_c  # kinematic world foot velocity, with the predicted v
            vel = vel_c
            if cfg.foot_rolling and self._foot_radius > 0.0:
                # the foot sphere rolls on the ground: its centre moves at w_shank x r n
                v_roll = self._legs.rolling_velocity(q12, qd12, att.R, att.omega,
                                                     terrain.rolling_gradient())
                vel = vel_c + v_roll
            # --- slip gate (feet past their touch-down ramp)
            stance = slip.gate(vel, stance, ramp, dt)
            self._slipped |= slip.slipping
        else:
            stance = slip.hold(in_contact, stance)

        # --- IMU against the legs (raises the acceleration noise on a mismatch)
        mismatch = kf.check_imu_legs(joint_ok, stance, trust, vel, accel_noise, dt)

        terrain.decay_offset(dt)

        # --- foot process model (after the slip decision, so a slipping foot floats free)
        inflate = kf.predict_feet(v_roll, stance, trust, dt)
        if v_roll is not None:
            self._roll_dz += v_roll[:, 2] * stance * dt
        self._roll_dz[~(terrain.foothold_in_stance & stance)] = 0.0

        # --- correct
        if joint_ok:
            feet = x[6:].reshape(4, 3)
            ground = terrain.feet_ground(feet)
            contact_fault = contacts.contact_fault(in_contact, feet)
            use_h = (stance & ~contact_fault & terrain.valid
                     & (np.abs(feet[:, 2] - ground) <= cfg.height_gate))
            kf.correct(rel, vel, ground, stance, use_h, inflate)

            # --- touch-down anchors, footholds and terrain plane
            contacts.anchor(stance, ramp, x[6:].reshape(4, 3))
            terrain.update(x[6:].reshape(4, 3), x[0:2], in_contact, stance, contact_fault,
                           trust, dt, att.R, self._raw_flags(contact_raw4))
            foot_vel = x[_V] - vel_c
        contacts.release(in_contact)
        slip.track(x[_V], dt)

        return self._output(t, True, stance, trust, foot_vel, not imu_ok, imu_fault,
                            not joint_ok, contact_fault, mismatch)

    def _output(self, t: float, ready: bool, stance: np.ndarray, trust: np.ndarray,
                foot_vel: np.ndarray, imu_dropout: bool, imu_fault: bool, joint_fault: bool,
                contact_fault: np.ndarray, mismatch: bool = False) -> EstimatorOutput:
        """Assemble the output dataclass from the current state."""
        x = self._kf.x
        att, terrain = self._att, self._terrain
        if ready:
            pos = x[_P].copy()
            vel = x[_V].copy()
            ground = (terrain.ground_height(pos[:2]) if terrain.valid
                      else self._init_ground)
            pitch, roll = terrain.angles(att.R)
            pcov = self._kf.P[0:3, 0:3].copy()
            vcov = self._kf.P[3:6, 3:6].copy()
        else:
            pos = np.array([self._init_xy[0], self._init_xy[1], self._init_ground])
            vel = np.zeros(3)
            ground, pitch, roll = self._init_ground, 0.0, 0.0
            pcov = np.eye(3) * 1e6
            vcov = np.eye(3) * 1e6
        slipping = self._slip.slipping.copy() if ready else np.zeros(NUM_LEGS, dtype=bool)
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
            velocity_body=att.R.T @ vel,
            quat_wxyz=att.quat.copy(),
            angular_velocity_body=att.omega.copy(),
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
