"""MuJoCo simulation core of SCalf-III (pure Python, no rclpy).

The sim node is a thin adapter around SimCore: it calls step_control() once per control
tick with the commanded joint torques and publishes the readers' results. All MuJoCo
lookups are by name. Readings are taken after mj_forward on the current state, so sensors,
contacts and ground truth describe the same instant (`time`).

Frames (docs/conventions.md): world = odom (z up), body = base_link at the torso centre B.
Quaternions are (w, x, y, z).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Mapping, Sequence

import mujoco
import numpy as np
from scalf_description.kinematics import LegKinematics
from scalf_description.params import (
    JOINT_NAMES,
    LEG_NAMES,
    NUM_JOINTS,
    NUM_LEGS,
    RobotParams,
    load_robot_params,
)

from scalf_sim import mjcf, model_mismatch
from scalf_sim.actuator_model import HydraulicActuator
from scalf_sim.profile import SimProfile, load_profile
from scalf_sim.readings import ContactReading, GroundTruth, ImuNoise, ImuReading, JointState
from scalf_sim.sensor_models import ContactModel, ImuModel, JointSensorModel, quat_mul

__all__ = ["ContactReading", "GroundTruth", "ImuNoise", "ImuReading", "JointState", "SimCore",
           "SPAWNS"]

SPAWNS = ("stand", "crouch")


def _vec(x: Any, n: int, what: str) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    if a.shape != (n,):
        raise ValueError(f"{what}: expected {n} values, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: values must be finite, got {a.tolist()}")
    return a


class SimCore:
    """SCalf-III in a MuJoCo world, stepped one control period at a time."""

    def __init__(
        self,
        world: str = "flat",
        world_params: Mapping[str, Any] | None = None,
        robot_params: RobotParams | None = None,
        physics_dt: float = 0.001,
        control_dt: float = 0.002,
        imu_noise: ImuNoise | Mapping[str, Any] | None = None,
        seed: int = 0,
        spawn: str = "stand",
        spawn_drop: float = 0.02,
        contact_threshold: float = 1.0,
        model_file: str | None = None,
        profile: SimProfile | str | None = None,
    ) -> None:
        """world: one of mjcf.WORLDS; world_params: keyword parameters of that world; physics_dt:
        MuJoCo timestep [s]; control_dt: one step_control() [s], an integer multiple of
        physics_dt; spawn: 'stand' (home pose) or 'crouch'; spawn_drop: height of the feet
        above the ground at reset [m]; contact_threshold: |force| above which a foot counts
        as in contact (ideal; realistic: the profile's) [N]; model_file: an MJCF scene file
        loaded instead of the generated world (it must name the joints, actuators, sites
        and sensors of mjcf.build_robot_xml; FileNotFoundError if missing, ValueError if
        MuJoCo rejects it, RuntimeError if a name is missing); profile: 'ideal' (default),
        'realistic' (the numbers of the package's config/sim.yaml) or a SimProfile
        (scalf_sim.profile). The legacy imu_noise applies to the ideal profile only; the
        realistic one draws its model mismatch here, once, from `seed` (model_mismatch();
        reset() re-seeds the noise)."""
        if not (math.isfinite(physics_dt) and physics_dt > 0.0):
            raise ValueError(f"physics_dt must be > 0, got {physics_dt}")
        if not (math.isfinite(control_dt) and control_dt > 0.0):
            raise ValueError(f"control_dt must be > 0, got {control_dt}")
        n = round(control_dt / physics_dt)
        if n < 1 or abs(n * physics_dt - control_dt) > 1e-9 * control_dt:
            raise ValueError(f"control_dt {control_dt} must be an integer multiple of "
                             f"physics_dt {physics_dt}")
        if spawn not in SPAWNS:
            raise ValueError(f"unknown spawn {spawn!r}; known: {SPAWNS}")
        if not (math.isfinite(spawn_drop) and spawn_drop >= 0.0):
            raise ValueError(f"spawn_drop must be >= 0, got {spawn_drop}")
        self.params = robot_params if robot_params is not None else load_robot_params()
        self.world = world
        self.world_params = dict(world_params or {})
        self.physics_dt = float(physics_dt)
        self.control_dt = float(control_dt)
        self.n_substeps = int(n)
        self.imu_noise = (imu_noise if isinstance(imu_noise, ImuNoise)
                          else ImuNoise.from_dict(imu_noise))
        self.seed = int(seed)
        self.spawn = spawn
        self.spawn_drop = float(spawn_drop)
        self.contact_threshold = float(contact_threshold)
        self.kinematics = LegKinematics(self.params)
        self.profile = load_profile(profile if profile is not None else "ideal")
        pr = self.profile
        if not pr.is_ideal and self.imu_noise != ImuNoise():
            raise ValueError("imu_noise (the imu_* parameters) applies to the ideal profile "
                             f"only; the {pr.name} profile models the IMU itself")
        self.mismatch = model_mismatch.draw(pr, self.seed, draw_friction=not model_file
                                            and "friction" not in self.world_params)
        if self.mismatch.friction is not None:
            self.world_params["friction"] = self.mismatch.friction

        if model_file:
            if not Path(model_file).is_file():
                raise FileNotFoundError(f"MJCF file not found: {model_file}")
            self.model = mujoco.MjModel.from_xml_path(str(model_file))
        else:
            xml = mjcf.build_world(world, self.params, **self.world_params)
            self.model = mujoco.MjModel.from_xml_string(xml, mjcf.robot_assets(self.params))
        self.model.opt.timestep = self.physics_dt
        self.data = mujoco.MjData(self.model)
        self._index()
        self.torque_limits = np.array(self.params.torque_limits, dtype=float)
        if not pr.is_ideal:
            model_mismatch.apply(self.model, self.data, self._torso, self.mismatch)
            self._actuator = HydraulicActuator(pr.actuator_time_constant,
                                               pr.actuator_delay_ticks, self.torque_limits,
                                               self.physics_dt)
            self._imu_model = ImuModel(pr, self.physics_dt, self.control_dt, self.n_substeps)
            self._joint_model = JointSensorModel(pr, self.torque_limits, self.control_dt)
            self._contact_model = ContactModel(pr)
        self.reset()

    # ------------------------------------------------------------------ set-up
    def _id(self, obj: mujoco.mjtObj, name: str) -> int:
        i = mujoco.mj_name2id(self.model, obj, name)
        if i < 0:
            raise RuntimeError(f"MJCF has no {obj.name} named {name!r}")
        return i

    def _index(self) -> None:
        m, o = self.model, mujoco.mjtObj
        jids = [self._id(o.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jids])
        self._vadr = np.array([m.jnt_dofadr[j] for j in jids])
        self._act = np.array([self._id(o.mjOBJ_ACTUATOR, n) for n in JOINT_NAMES])
        root = self._id(o.mjOBJ_JOINT, mjcf.ROOT_JOINT)
        self._root_q = int(m.jnt_qposadr[root])
        self._root_v = int(m.jnt_dofadr[root])
        self._torso = self._id(o.mjOBJ_BODY, mjcf.TORSO_BODY)
        self._foot_geom = {self._id(o.mjOBJ_GEOM, f"{leg}_foot"): i
                           for i, leg in enumerate(LEG_NAMES)}
        self._foot_site = np.array([self._id(o.mjOBJ_SITE, f"{leg}_foot")
                                    for leg in LEG_NAMES])

        def sens(name: str) -> slice:
            s = self._id(o.mjOBJ_SENSOR, name)
            a = int(m.sensor_adr[s])
            return slice(a, a + int(m.sensor_dim[s]))

        self._s_gyro = sens("imu_gyro")
        self._s_accel = sens("imu_accel")
        self._s_quat = sens("imu_quat")
        self._s_range = sens("terrain_range")
        pj = mujoco.mj_name2id(m, o.mjOBJ_JOINT, mjcf.PENDULUM_JOINT)
        self._pend_q = int(m.jnt_qposadr[pj]) if pj >= 0 else None
        self._pend_v = int(m.jnt_dofadr[pj]) if pj >= 0 else None
        eq = mujoco.mj_name2id(m, o.mjOBJ_EQUALITY, mjcf.PENDULUM_HOLD)
        self._pend_eq = eq if eq >= 0 else None
        self._pend_angle = float(m.eq_data[eq, 0]) if eq >= 0 else 0.0

    # ------------------------------------------------------------------ control
    def reset(self, spawn: str | None = None, seed: int | None = None) -> None:
        """Back to the spawn pose at t = 0: joints at the home pose ('stand') or crouched
        ('crouch'), torso level at the origin with the feet spawn_drop above flat ground,
        zero velocity, pendulum held, no disturbance; re-seeds the sensor noise (the model
        mismatch stays what the constructor drew)."""
        spawn = self.spawn if spawn is None else spawn
        if spawn not in SPAWNS:
            raise ValueError(f"unknown spawn {spawn!r}; known: {SPAWNS}")
        if seed is not None:
            self.seed = int(seed)
        m, d, p = self.model, self.data, self.params
        mujoco.mj_resetData(m, d)
        if spawn == "stand":
            q = np.array(p.home_q, dtype=float)
        else:
            q = self.kinematics.crouch_q()
        feet_body = self.kinematics.foot_in_body_all(q)
        z = p.foot_radius - float(np.min(feet_body[:, 2])) + self.spawn_drop
        d.qpos[self._root_q:self._root_q + 7] = (0.0, 0.0, z, 1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qadr] = q
        if self._pend_q is not None:
            d.qpos[self._pend_q] = self._pend_angle
            d.eq_active[self._pend_eq] = 1
        d.ctrl[:] = 0.0
        self._disturbance = np.zeros(6)
        self._disturbance_steps = 0
        self._accel_sum = np.zeros(3)
        self._accel_mean: np.ndarray | None = None
        self._rng = np.random.default_rng(self.seed)
        nz = self.imu_noise
        self._gyro_bias = np.asarray(nz.gyro_bias, float) + nz.gyro_bias_std * \
            self._rng.standard_normal(3)
        self._accel_bias = np.asarray(nz.accel_bias, float) + nz.accel_bias_std * \
            self._rng.standard_normal(3)
        mujoco.mj_forward(m, d)
        if self.profile.is_ideal:
            self._imu = self._ideal_imu()
            return
        s, sd = self.sensordata_slices(), d.sensordata
        self._actuator.reset()
        self._imu_model.reset(self.seed, *(sd[x].copy() for x in s))
        self._imu = ImuReading(*self._imu_model.read(sd[s[0]], sd[s[2]]))
        self._js = JointState(*self._joint_model.reset(
            self.seed, d.qpos[self._qadr], d.actuator_force[self._act]))
        self._fc = ContactReading(*self._contact_model.reset(self.seed, self._contact_forces()))

    def sensordata_slices(self) -> tuple[slice, slice, slice]:
        """sensordata slices of the IMU's gyro, accelerometer and orientation."""
        return self._s_gyro, self._s_accel, self._s_quat

    def clamp_torques(self, tau12: Sequence[float] | np.ndarray) -> np.ndarray:
        """Validated (12,) torques clipped to +-torque_limits. Non-finite -> ValueError."""
        tau = _vec(tau12, NUM_JOINTS, "joint torques")
        return np.clip(tau, -self.torque_limits, self.torque_limits)

    def step_control(self, tau12: Sequence[float] | np.ndarray) -> None:
        """Apply the joint torques (JOINT_NAMES order, clamped to the torque limits) for one
        control period: n_substeps physics steps, zero-order hold (realistic profile: through
        the hydraulic actuator model, integrated at the physics rate)."""
        m, d = self.model, self.data
        ideal = self.profile.is_ideal
        if ideal:
            d.ctrl[self._act] = self.clamp_torques(tau12)
        else:
            self._actuator.command(self.clamp_torques(tau12))
            sg, sa, sq = self.sensordata_slices()
        acc = self._accel_sum
        acc[:] = 0.0
        for _ in range(self.n_substeps):
            if self._disturbance_steps > 0:
                d.xfrc_applied[self._torso] = self._disturbance
                self._disturbance_steps -= 1
            else:
                d.xfrc_applied[self._torso] = 0.0
            if not ideal:
                d.ctrl[self._act] = self._actuator.step()
            mujoco.mj_step(m, d)
            acc += d.sensordata[self._s_accel]  # specific force during that physics step
            if not ideal:  # rate and orientation at the step's start, force during it
                self._imu_model.push(d.sensordata[sg], d.sensordata[sa], d.sensordata[sq])
        # The IMU reports the mean specific force over the control period (as an IMU that
        # samples at the physics rate and averages): no push or impact falls between two
        # control-rate samples (an instantaneous sample lost one tick of every push).
        self._accel_mean = acc / self.n_substeps
        d.xfrc_applied[self._torso] = self._disturbance if self._disturbance_steps else 0.0
        mujoco.mj_forward(m, d)
        if ideal:
            self._imu = self._ideal_imu()
            return
        # the realistic readings of this tick, sampled once (the readers only return them)
        self._imu_model.advance()
        self._imu = ImuReading(*self._imu_model.read(d.sensordata[sg], d.sensordata[sq]))
        self._js = JointState(*self._joint_model.sample(d.qpos[self._qadr],
                                                        d.actuator_force[self._act]))
        self._fc = ContactReading(*self._contact_model.sample(self._contact_forces()))

    def damping_torques(self, kd: float | Sequence[float] | np.ndarray) -> np.ndarray:
        """Safe behaviour without commands: tau = -kd qd, clamped (kd scalar or (12,)); qd
        is the true velocity (ideal) or the drive's measured one (realistic)."""
        kd_arr = np.broadcast_to(np.asarray(kd, dtype=float), (NUM_JOINTS,))
        if not np.all(np.isfinite(kd_arr)) or np.any(kd_arr < 0.0):
            raise ValueError(f"kd must be finite and >= 0, got {kd}")
        qd = self.data.qvel[self._vadr] if self.profile.is_ideal else self._js.qd
        return self.clamp_torques(-kd_arr * qd)

    def apply_disturbance(self, force3: Sequence[float], torque3: Sequence[float],
                          duration: float) -> None:
        """Push the torso (at its COM, world frame) with force [N] and torque [N m] for
        duration [s] of sim time, from the next physics step; replaces a running push."""
        f = _vec(force3, 3, "disturbance force")
        t = _vec(torque3, 3, "disturbance torque")
        if not (isinstance(duration, (int, float)) and math.isfinite(duration)
                and duration >= 0.0):
            raise ValueError(f"disturbance duration must be finite and >= 0, got {duration}")
        self._disturbance = np.concatenate((f, t))
        self._disturbance_steps = int(round(duration / self.physics_dt))

    @property
    def has_pendulum(self) -> bool:
        """True in the pendulum world."""
        return self._pend_eq is not None

    def release_pendulum(self) -> None:
        """Let the pendulum swing (deactivates the hold equality)."""
        if self._pend_eq is None:
            raise RuntimeError(f"world {self.world!r} has no pendulum")
        self.data.eq_active[self._pend_eq] = 0

    # ------------------------------------------------------------------ readers
    @property
    def time(self) -> float:
        """Sim time [s]."""
        return float(self.data.time)

    def joint_state(self) -> JointState:
        """q, qd and measured effort (applied torque) of the 12 joints (realistic: encoder
        and effort sensor models, sampled at the last step)."""
        if not self.profile.is_ideal:
            return JointState(*(x.copy() for x in self._js))
        d = self.data
        return JointState(q=d.qpos[self._qadr].copy(), qd=d.qvel[self._vadr].copy(),
                          effort=d.actuator_force[self._act].copy())

    def imu(self) -> ImuReading:
        """Torso IMU of this tick: ideal with the legacy noise and bias, or the realistic
        model; sampled once per step (calling this again returns the same reading)."""
        return ImuReading(*(x.copy() for x in self._imu))

    def _ideal_imu(self) -> ImuReading:
        """The ideal IMU sample with the legacy ImuNoise (seeded generator)."""
        s, nz, rng = self.data.sensordata, self.imu_noise, self._rng
        gyro = s[self._s_gyro] + self._gyro_bias
        accel = (s[self._s_accel] if self._accel_mean is None else self._accel_mean) \
            + self._accel_bias
        quat = s[self._s_quat].copy()
        if nz.gyro_std > 0.0:
            gyro = gyro + nz.gyro_std * rng.standard_normal(3)
        if nz.accel_std > 0.0:
            accel = accel + nz.accel_std * rng.standard_normal(3)
        if nz.quat_std > 0.0:
            half = 0.5 * nz.quat_std * rng.standard_normal(3)
            dq = np.array((1.0, *half))
            quat = quat_mul(quat, dq / np.linalg.norm(dq))
        return ImuReading(quat=quat / np.linalg.norm(quat), gyro=np.array(gyro),
                          accel=np.array(accel))

    def foot_contacts(self) -> ContactReading:
        """Per foot: force of everything touching it ON the foot (world frame, summed over
        its contacts, from mj_contactForce), flag = |force| > contact_threshold (realistic:
        the noisy, delayed force of the contact model and its threshold)."""
        if not self.profile.is_ideal:
            return ContactReading(*(x.copy() for x in self._fc))
        return self.true_foot_contacts()

    def true_foot_contacts(self) -> ContactReading:
        """Ground truth (evaluation only, never for controllers): the true force on each foot
        now, flag = |force| > contact_threshold. The ideal profile's sensor reading."""
        force = self._contact_forces()
        return ContactReading(contact=np.linalg.norm(force, axis=1) > self.contact_threshold,
                            force=force)

    def _contact_forces(self) -> np.ndarray:
        """(4, 3) true ground reaction force on each foot, world frame [N]."""
        m, d = self.model, self.data
        force = np.zeros((NUM_LEGS, 3))
        f6 = np.zeros(6)
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom[0]), int(con.geom[1])
            i1, i2 = self._foot_geom.get(g1), self._foot_geom.get(g2)
            if i1 is None and i2 is None:
                continue
            mujoco.mj_contactForce(m, d, c, f6)
            # contact frame rows: normal (geom1 -> geom2), tangents; f6 acts on geom2
            fw = con.frame.reshape(3, 3).T @ f6[:3]
            if i2 is not None:
                force[i2] += fw
            if i1 is not None:
                force[i1] -= fw
        return force

    def model_mismatch(self) -> dict[str, Any]:
        """The profile's drawn robot and ground (payload [kg], COM offset [m], friction [-]:
        None = the world's own) and turn-on IMU errors; all zero / None for ideal."""
        out = {"profile": self.profile.name, **self.mismatch.as_dict()}
        if not self.profile.is_ideal:
            im = self._imu_model
            out.update(gyro_turn_on_bias=[float(x) for x in im.turn_on_bias],
                       heading_drift_rate=float(im.drift_rate))
        if out["friction"] is None and "friction" in self.world_params:
            out["friction"] = float(self.world_params["friction"])
        return out

    def imu_variances(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Per-axis variances of the IMU's orientation [rad^2], rate [rad^2/s^2] and specific
        force [m^2/s^4] errors (white noise + in-run bias; sensor_msgs/Imu covariances)."""
        pr, nz = self.profile, self.imu_noise
        if pr.is_ideal:
            return (np.full(3, nz.quat_std ** 2), np.full(3, nz.gyro_std ** 2),
                    np.full(3, nz.accel_std ** 2))
        im = self._imu_model
        return (np.array((pr.imu_tilt_error, pr.imu_tilt_error, pr.imu_heading_error)) ** 2,
                np.full(3, im.gyro_std ** 2 + pr.imu_gyro_bias_stability ** 2),
                np.full(3, im.accel_std ** 2 + pr.imu_accel_bias_stability ** 2))

    def ground_truth(self) -> GroundTruth:
        """Torso position, orientation, world linear and body angular velocity."""
        d, a, v = self.data, self._root_q, self._root_v
        return GroundTruth(position=d.qpos[a:a + 3].copy(), quat=d.qpos[a + 3:a + 7].copy(),
                           lin_vel_world=d.qvel[v:v + 3].copy(),
                           ang_vel_body=d.qvel[v + 3:v + 6].copy())

    def foot_positions(self) -> np.ndarray:
        """(4, 3) foot sphere centres, world frame (evaluation / tests)."""
        return self.data.site_xpos[self._foot_site].copy()

    def terrain_range(self) -> float:
        """Distance along the forward range sensor (30 deg below horizontal) to the
        terrain [m]; math.inf if nothing is hit."""
        r = float(self.data.sensordata[self._s_range][0])
        return math.inf if r < 0.0 else r

    def warnings(self) -> dict[str, int]:
        """MuJoCo warning counters that are non-zero, by name."""
        out = {}
        for name, w in mujoco.mjtWarning.__members__.items():
            if name != "mjNWARNING" and self.data.warning[int(w)].number:
                out[name] = int(self.data.warning[int(w)].number)
        return out

    def render(self, width: int = 640, height: int = 480, camera: str = "track") -> np.ndarray:
        """Offscreen RGB frame (height, width, 3) uint8; needs an OpenGL backend
        (e.g. MUJOCO_GL=egl). The renderer is created on first use."""
        r = getattr(self, "_renderer", None)
        if r is None or (r.width, r.height) != (width, height):
            if r is not None:
                r.close()
            r = self._renderer = mujoco.Renderer(self.model, height=height, width=width)
        r.update_scene(self.data, camera=camera)
        return r.render()
