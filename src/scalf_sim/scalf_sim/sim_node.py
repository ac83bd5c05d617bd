"""MuJoCo simulation bridge node: a thin adapter around `scalf_sim.sim_core.SimCore`.

It owns time: every control tick k it publishes /clock, /joint_states, /imu, /foot_contacts,
/terrain_range and /ground_truth/odom, all stamped t_k = k * control period.

- lockstep (default): after publishing tick k it waits for the /joint_commands whose stamp is
  t_k, then steps one control period. Runs are reproducible on any machine.
- realtime: a wall-clock timer steps at the control rate with the newest command.

In both modes nothing steps before the first command (the current tick is re-sent every
`resend_period` so late joiners see it). After that, if commands stop for longer than
`command_timeout` (wall time), the sim applies joint damping (tau = -kd * qd), logs an error
once, and keeps stepping in real time (as fast as it can when it cannot keep up: the backlog
is dropped, so commands and signals are still served) and publishing; a command for the
current tick, or while damped one at most `resume_window` (sim) older, resumes normal
operation. /disturbance (WrenchStamped, world frame) pushes the torso for
`disturbance_duration` seconds, starting at its header stamp if that lies in the future.

What reaches the actuators goes through `scalf_sim.command_gate.CommandGate`: a command with
wrong names, a wrong length, NaN or inf, or an effort beyond `command_reject_factor` times
the torque limit is rejected with one line per kind, and its tick is stepped with joint
damping (counted; the totals are logged at shutdown). The `/estop` service
(std_srvs/SetBool: true engages, false releases) closes the valves: from the next step every
command is replaced by joint damping until it is released. It answers with the tick it
acted at; /estop_state (std_msgs/Bool, transient local) says whether it is engaged.

Fault injection (tests, docs/robustness.md), from sim time `fault_start`, seeded by `seed`
(its own generator: the sensor noise does not change): `fault_imu_dropout_prob` publishes a
tick's IMU sample with NaN readings (a sample the driver lost) with that probability;
`fault_contact_foot` (0-3 = RF LF RH LH) gets a `fault_contact_mode` `stuck` sensor (flag and
force frozen at the first loaded reading: it reports stance through every swing) or a `noisy`
flag (inverted with probability `fault_contact_prob` per tick; the force stays true).

In realtime mode the sim counts met and missed control deadlines (`realtime_stats`) and
publishes the cumulative counters every `realtime_stats_period` on /sim/realtime_stats
(diagnostic_msgs/DiagnosticStatus); the totals are logged at shutdown. `viewer:=true` opens
MuJoCo's passive viewer when a display exists (headless otherwise, with a warning).
`profile` selects the sensor and actuator models (scalf_sim.profile: ideal | realistic, every
number a `realistic.*` parameter); the drawn model mismatch is logged once at start.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticStatus, KeyValue
from geometry_msgs.msg import WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import Imu, JointState, Range
from std_msgs.msg import Bool
from std_srvs.srv import SetBool, Trigger

from scalf_description.params import JOINT_NAMES
from scalf_description.ros_params import (
    LOCKSTEP_QOS, ConfigError, P, declare_all, load_robot, ns_to_stamp, robot_params_param,
    run_node, spin_events, stamp_to_ns)
from scalf_msgs.msg import FootContacts
from scalf_sim.command_gate import CommandGate
from scalf_sim.realtime_stats import DeadlineMonitor, DeadlineSnapshot, snapshot_to_pairs
from scalf_sim.profile import PROFILES, param_specs, profile_from_params
from scalf_sim.sim_core import SimCore
from scalf_sim.sim_params import IMU_NOISE_PARAMS

PARAMS = [
    robot_params_param(),
    P("world", "flat", "world: flat, slope, rough, pendulum, block", read_only=True),
    P("model_file", "", "MJCF scene file to load instead of the generated world (names as "
      "in scalf3.xml), empty = generated [path]", read_only=True),
    P("slope_deg", 30.0, "slope world: inclination [deg]", 0.0, 45.0, read_only=True),
    P("friction", 0.0, "ground friction coefficient, 0 = the world's own (robot.yaml; drawn "
      "in the realistic profile), else >= 0.05 [-]", 0.0, 2.0, read_only=True),
    P("pendulum_mass", 60.0, "pendulum world: bob mass [kg] (paper §3.2)", 1.0, 500.0,
      read_only=True),
    P("pendulum_height", 1.4, "pendulum world: pivot height [m] (paper §3.2)", 0.9, 3.0,
      read_only=True),
    P("pendulum_x", 0.0, "pendulum world: pivot x, where it strikes the torso [m]", -100.0,
      100.0, read_only=True),
    P("rough_seed", 1, "rough world: random seed [-]", 0, 1_000_000, read_only=True),
    P("rough_amplitude", 0.04, "rough world: bump height, 0 to this [m]", 0.001, 0.3,
      read_only=True),
    P("rough_length", 130.0, "rough world: patch length along x, from 5 m behind the spawn "
      "point [m]", 6.0, 500.0, read_only=True),
    P("rough_width", 6.0, "rough world: patch width across y [m]", 1.0, 100.0,
      read_only=True),
    P("physics_rate", 1000.0, "physics rate [Hz] (>= 1 kHz)", 1000.0, 10000.0, read_only=True),
    P("control_rate", 500.0, "control rate [Hz]", 50.0, 2000.0, read_only=True),
    P("mode", "lockstep", "lockstep | realtime", read_only=True),
    P("command_timeout", 0.5, "wall time without commands before damping [s]", 0.01, 60.0),
    P("resend_period", 0.2, "re-send the current tick while waiting [s]", 0.01, 10.0),
    P("resume_window", 0.5, "while damped, a command this much older than the current tick "
      "resumes [s, sim]", 0.0, 10.0),
    P("damping_kd", 80.0, "joint damping gain of the safe behaviour [N m s/rad]", 0.0, 2000.0),
    P("command_reject_factor", 2.0, "a /joint_commands effort beyond this times the joint's "
      "torque limit is rejected and the tick damped [-]", 1.0, 100.0, read_only=True),
    P("disturbance_duration", 0.2, "duration of one /disturbance push [s]", 0.001, 10.0),
    P("disturbance_max_force", 20000.0, "largest accepted push force [N]", 0.0, 1.0e6),
    P("disturbance_max_torque", 5000.0, "largest accepted push torque [N m]", 0.0, 1.0e6),
    P("disturbance_max_pending", 1000, "most pushes queued for later stamps [-]", 1, 100000),
    P("imu_gyro_noise", 0.0, "IMU gyro white noise std [rad/s]", 0.0, 1.0),
    P("imu_accel_noise", 0.0, "IMU accelerometer white noise std [m/s^2]", 0.0, 10.0),
    P("imu_gyro_bias", 0.0, "IMU gyro constant bias, each axis [rad/s]", -0.5, 0.5),
    P("imu_accel_bias", 0.0, "IMU accelerometer constant bias, each axis [m/s^2]", -2.0, 2.0),
    P("imu_orientation_noise", 0.0, "IMU orientation noise std [rad]", 0.0, 0.5),
    P("spawn", "stand", "spawn pose: stand (home pose) or crouch", read_only=True),
    P("spawn_drop", 0.02, "spawn height above the stand pose [m]", 0.0, 1.0, read_only=True),
    P("seed", 0, "random seed of the sensor noise and model mismatch [-]", 0, 2**31 - 1,
      read_only=True),
    P("profile", "ideal", f"sensor and actuator models: {' | '.join(PROFILES)}",
      read_only=True),
    P("fault_start", 0.0, "fault injection: sim time the faults begin [s]", 0.0, 1.0e6,
      read_only=True),
    P("fault_imu_dropout_prob", 0.0, "fault injection: probability of a NaN IMU sample per "
      "tick [-]", 0.0, 1.0, read_only=True),
    P("fault_contact_foot", -1, "fault injection: foot with a faulty contact sensor, "
      "0-3 = RF LF RH LH, -1 = none [-]", -1, 3, read_only=True),
    P("fault_contact_mode", "stuck", "fault injection: stuck (frozen loaded reading) or "
      "noisy (flag inverted at random)", read_only=True),
    P("fault_contact_prob", 0.1, "fault injection: noisy flag inversion probability per "
      "tick [-]", 0.0, 1.0, read_only=True),
    P("odom_frame", "odom", "world frame id (REP-105)", read_only=True),
    P("base_frame", "base_link", "torso frame id (REP-105)", read_only=True),
    P("imu_frame", "imu_link", "IMU frame id", read_only=True),
    P("range_frame", "range_link", "terrain range sensor frame id", read_only=True),
    P("stop_after", 0.0, "stop stepping at this sim time, 0 = never [s]", 0.0, 1.0e6),
    P("realtime_stats_period", 1.0, "realtime mode: /sim/realtime_stats period [s wall]", 0.05,
      60.0, read_only=True),
    P("viewer", False, "open MuJoCo's passive viewer (needs a display)", read_only=True),
    P("viewer_rate", 30.0, "viewer refresh rate [Hz wall]", 1.0, 240.0, read_only=True),
]

# Depth 100: a slow reader (a test probe, the recorder) keeps up to 0.2 s of backlog without
# losing samples; lockstep itself has only one tick in flight. /joint_states and
# /foot_contacts are also transient local (ros_params.LOCKSTEP_QOS): the planner and the FSM
# read them by stamp.
RELIABLE = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


class SimNode(Node):
    """ROS adapter of SimCore."""

    def __init__(self) -> None:
        super().__init__("sim")
        try:  # the realistic.* parameters, their defaults from the package's sim.yaml
            self.p = declare_all(self, PARAMS + [P(*s, read_only=True) for s in param_specs()])
            profile = profile_from_params(self.p)
        except (OSError, ValueError) as exc:
            raise ConfigError(f"sim profile: {exc}") from None
        if self.p["mode"] not in ("lockstep", "realtime"):
            raise ConfigError(f"parameter 'mode' must be lockstep or realtime, "
                              f"got '{self.p['mode']}'")
        if self.p["fault_contact_mode"] not in ("stuck", "noisy"):
            raise ConfigError("parameter 'fault_contact_mode' must be stuck or noisy, got "
                              f"'{self.p['fault_contact_mode']}'")
        if 0.0 < self.p["friction"] < 0.05:
            raise ConfigError(f"parameter 'friction' must be 0 (the world's own) or >= 0.05, "
                              f"got {self.p['friction']}")
        robot = load_robot(self.p["robot_params_file"])
        world_params = {"flat": {}, "block": {},
                        "slope": {"slope_deg": self.p["slope_deg"]},
                        "rough": {"seed": self.p["rough_seed"],
                                  "amplitude": self.p["rough_amplitude"],
                                  "length": self.p["rough_length"],
                                  "width": self.p["rough_width"]},
                        "pendulum": {"pendulum_mass": self.p["pendulum_mass"],
                                     "pivot_height": self.p["pendulum_height"],
                                     "pivot_x": self.p["pendulum_x"]},
                        }.get(self.p["world"], {})
        if self.p["friction"] > 0.0:
            world_params["friction"] = self.p["friction"]
        try:
            self.core = SimCore(
                self.p["world"], world_params, robot,
                physics_dt=1.0 / self.p["physics_rate"],
                control_dt=1.0 / self.p["control_rate"],
                imu_noise={key: self.p[name] for name, key in IMU_NOISE_PARAMS.items()},
                seed=self.p["seed"], spawn=self.p["spawn"], spawn_drop=self.p["spawn_drop"],
                model_file=self.p["model_file"] or None, profile=profile)
        except (ValueError, OSError, TypeError, RuntimeError) as exc:
            what = (f"MJCF file '{self.p['model_file']}'" if self.p["model_file"]
                    else f"world '{self.p['world']}'")
            raise ConfigError(f"{what}: {exc}") from None
        self.period_ns = int(round(1e9 / self.p["control_rate"]))
        self.tick = 0
        self.lockstep = self.p["mode"] == "lockstep"
        self.n = len(JOINT_NAMES)
        self.tau = np.zeros(self.n)
        self.first_command = False
        self.damping = False
        self.last_cmd_wall = time.monotonic()
        self.last_pub_wall = 0.0
        self.pending_push: list[tuple[int, np.ndarray, np.ndarray]] = []
        self.gate = CommandGate(self.core.torque_limits, self.p["command_reject_factor"])
        self.warned: set[str] = set()
        self.stopped = False
        self.cmd_stamp: int | None = None
        self.deadlines: DeadlineMonitor | None = None
        self.viewer = None
        self.viewer_threads: list = []
        self.viewer_next = 0.0
        self.fault_rng = np.random.default_rng(self.p["seed"] + 7919)
        self.fault_start_ns = int(round(self.p["fault_start"] * 1e9))
        self.stuck: tuple[bool, np.ndarray] | None = None
        self.fault_draw = (-1, 1.0, 1.0)  # (tick, IMU draw, contact draw)
        self.faults_on = (self.p["fault_imu_dropout_prob"] > 0.0
                          or self.p["fault_contact_foot"] >= 0)

        self.pub_clock = self.create_publisher(Clock, "/clock", RELIABLE)
        self.pub_js = self.create_publisher(JointState, "/joint_states", LOCKSTEP_QOS)
        self.pub_imu = self.create_publisher(Imu, "/imu", RELIABLE)
        self.pub_fc = self.create_publisher(FootContacts, "/foot_contacts", LOCKSTEP_QOS)
        self.pub_gt = self.create_publisher(Odometry, "/ground_truth/odom", RELIABLE)
        # the true contact forces, for evaluation (flight phases), when the sensor is not
        self.pub_fc_gt = (None if self.core.profile.is_ideal else self.create_publisher(
            FootContacts, "/ground_truth/foot_contacts", RELIABLE))
        self.pub_range = self.create_publisher(Range, "/terrain_range", RELIABLE)
        self.create_subscription(JointState, "/joint_commands", self._on_command,
                                 RELIABLE)
        self.create_subscription(WrenchStamped, "/disturbance", self._on_disturbance, RELIABLE)
        self.create_service(Trigger, "/sim/release_pendulum", self._on_release)
        self.create_service(SetBool, "/estop", self._on_estop)
        self.pub_estop = self.create_publisher(Bool, "/estop_state", QoSProfile(
            depth=1, reliability=ReliabilityPolicy.RELIABLE,
            durability=DurabilityPolicy.TRANSIENT_LOCAL))
        self.pub_estop.publish(Bool(data=False))
        self._alloc_msgs()
        self.watchdog_period = min(0.02, self.p["command_timeout"] / 4)
        self.watchdog = self.create_timer(self.watchdog_period, self._on_watchdog)
        if not self.lockstep:
            self.create_timer(self.period_ns * 1e-9, self._on_realtime_tick)
            self.deadlines = DeadlineMonitor(self.period_ns)
            self.pub_rt = self.create_publisher(DiagnosticStatus, "/sim/realtime_stats",
                                                RELIABLE)
            self.create_timer(self.p["realtime_stats_period"], self._on_realtime_stats)
        if self.p["viewer"]:
            self._open_viewer()
        self.get_logger().info(
            f"{'MJCF' if self.p['model_file'] else 'world'} "
            f"'{self.p['model_file'] or self.p['world']}', {self.p['mode']}, physics "
            f"{self.p['physics_rate']:.0f} Hz, control {self.p['control_rate']:.0f} Hz; "
            "waiting for the first command")
        self.get_logger().info(f"sim profile: {self.core.model_mismatch()}")
        self._publish()

    # ----------------------------------------------------------------- messages
    def _alloc_msgs(self) -> None:
        self.m_clock = Clock()
        self.m_js = JointState()
        self.m_js.name = list(JOINT_NAMES)
        self.m_imu = Imu()
        self.m_imu.header.frame_id = self.p["imu_frame"]
        o2, g2, a2 = (np.diag(v).ravel().tolist() for v in self.core.imu_variances())
        self.m_imu.orientation_covariance = o2
        self.m_imu.angular_velocity_covariance = g2
        self.m_imu.linear_acceleration_covariance = a2
        self.m_fc = FootContacts()
        self.m_fc.header.frame_id = self.p["odom_frame"]
        self.m_fc_gt = FootContacts()
        self.m_fc_gt.header.frame_id = self.p["odom_frame"]
        self.m_gt = Odometry()
        self.m_gt.header.frame_id = self.p["odom_frame"]
        self.m_gt.child_frame_id = self.p["base_frame"]
        self.m_range = Range()
        self.m_range.header.frame_id = self.p["range_frame"]
        self.m_range.radiation_type = Range.INFRARED
        self.m_range.field_of_view = 0.01
        self.m_range.min_range = 0.05
        self.m_range.max_range = 10.0

    @staticmethod
    def _fill_contacts(msg: FootContacts, t_ns: int, flags, forces) -> None:
        """FootContacts for tick t_ns from 4 flags and (4, 3) world-frame forces [N]."""
        ns_to_stamp(t_ns, msg.header.stamp)
        msg.contact = [bool(f) for f in flags]
        for i in range(4):
            v = msg.force[i]
            v.x, v.y, v.z = float(forces[i][0]), float(forces[i][1]), float(forces[i][2])

    def _publish(self) -> None:
        """Publish every topic of the current tick: /clock first (the recorder stamps each
        message with the newest /clock), then the estimator's inputs (the critical path of
        a lockstep tick is sim -> estimator -> VMC -> sim), then ground truth and range."""
        t_ns = self.tick * self.period_ns
        self.last_pub_wall = time.monotonic()
        ns_to_stamp(t_ns, self.m_clock.clock)
        self.pub_clock.publish(self.m_clock)
        q, qd, eff = self.core.joint_state()
        ns_to_stamp(t_ns, self.m_js.header.stamp)
        self.m_js.position = q.tolist()
        self.m_js.velocity = qd.tolist()
        self.m_js.effort = eff.tolist()
        quat, gyro, acc = self.core.imu()
        flags, forces = self.core.foot_contacts()
        if self.faults_on and t_ns >= self.fault_start_ns:
            if self.fault_draw[0] != t_ns:  # one draw per tick (tick 0 may be re-sent)
                self.fault_draw = (t_ns, self.fault_rng.random(), self.fault_rng.random())
            if self.fault_draw[1] < self.p["fault_imu_dropout_prob"]:
                quat, gyro, acc = (np.full(4, np.nan), np.full(3, np.nan),
                                   np.full(3, np.nan))
            flags, forces = self._contact_fault(np.array(flags, dtype=bool),
                                                np.array(forces, dtype=float))
        im = self.m_imu
        ns_to_stamp(t_ns, im.header.stamp)
        im.orientation.w, im.orientation.x, im.orientation.y, im.orientation.z = (
            float(quat[0]), float(quat[1]), float(quat[2]), float(quat[3]))
        av, la = im.angular_velocity, im.linear_acceleration
        av.x, av.y, av.z = float(gyro[0]), float(gyro[1]), float(gyro[2])
        la.x, la.y, la.z = float(acc[0]), float(acc[1]), float(acc[2])
        self._fill_contacts(self.m_fc, t_ns, flags, forces)
        self.pub_js.publish(self.m_js)
        self.pub_imu.publish(self.m_imu)
        self.pub_fc.publish(self.m_fc)
        gt = self.core.ground_truth()
        m = self.m_gt
        ns_to_stamp(t_ns, m.header.stamp)
        pp, po = m.pose.pose.position, m.pose.pose.orientation
        pp.x, pp.y, pp.z = (float(x) for x in gt.position)
        po.w, po.x, po.y, po.z = (float(x) for x in gt.quat)
        tl, ta = m.twist.twist.linear, m.twist.twist.angular
        tl.x, tl.y, tl.z = (float(x) for x in gt.lin_vel_body)
        ta.x, ta.y, ta.z = (float(x) for x in gt.ang_vel_body)
        self.pub_gt.publish(self.m_gt)
        if self.pub_fc_gt is not None:
            true = self.core.true_foot_contacts()
            self._fill_contacts(self.m_fc_gt, t_ns, true.contact, true.force)
            self.pub_fc_gt.publish(self.m_fc_gt)
        ns_to_stamp(t_ns, self.m_range.header.stamp)
        rng = self.core.terrain_range()
        self.m_range.range = float(rng) if math.isfinite(rng) else math.inf
        self.pub_range.publish(self.m_range)
        if self.deadlines is not None:
            self.deadlines.published(t_ns, time.monotonic())

    def _contact_fault(self, flags: np.ndarray,
                       forces: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The injected contact-sensor fault of `fault_contact_foot` (see the module doc)."""
        i = self.p["fault_contact_foot"]
        if i < 0:
            return flags, forces
        if self.p["fault_contact_mode"] == "noisy":
            if self.fault_draw[2] < self.p["fault_contact_prob"]:
                flags[i] = not flags[i]
            return flags, forces
        if self.stuck is None and flags[i]:
            self.stuck = (True, forces[i].copy())
            self.get_logger().warning(f"fault injection: contact sensor of foot {i} stuck at "
                                      f"{forces[i][2]:.0f} N from now on")
        if self.stuck is not None:
            flags[i], forces[i] = self.stuck
        return flags, forces

    # ----------------------------------------------------------------- stepping
    def _step(self, tau: np.ndarray | None, cmd_stamp: int | None = None) -> None:
        """One control period with `tau` (the command stamped `cmd_stamp`); joint damping
        when `tau` is None (a rejected command) or the e-stop is engaged."""
        if tau is None or self.gate.estop:
            tau = self.core.damping_torques(self.p["damping_kd"])
        t_ns = self.tick * self.period_ns
        if self.deadlines is not None:
            self.deadlines.step(t_ns, cmd_stamp, time.monotonic())
        while self.pending_push and self.pending_push[0][0] <= t_ns:
            _, force, torque = self.pending_push.pop(0)
            self.core.apply_disturbance(force, torque, self.p["disturbance_duration"])
        self.core.step_control(tau)
        self.tick += 1
        if self.viewer is not None:
            self._sync_viewer()
        stop_after = self.p["stop_after"]
        if stop_after > 0.0 and self.tick * self.period_ns >= stop_after * 1e9:
            self.stopped = True
        self._publish()

    def _command_to_tau(self, msg: JointState) -> np.ndarray | None:
        """The torques of a command, or None (joint damping) when the gate rejects it (one
        line per kind)."""
        verdict = self.gate.check(msg.name, msg.effort)
        if verdict.tau is None:
            self._warn_once(f"cmd_{verdict.kind}", f"{verdict.text}: rejected, joint damping "
                            "for its tick (reported once per kind, counted)")
        return verdict.tau

    def _on_command(self, msg: JointState) -> None:
        if self.stopped:
            return
        stamp = stamp_to_ns(msg.header.stamp)
        now_ns = self.tick * self.period_ns
        if self.lockstep and stamp != now_ns and not (
                self.damping and now_ns - self.p["resume_window"] * 1e9 <= stamp < now_ns):
            # A stale or early command: wait for the one of the current tick. While damped
            # the sim steps in real time and a returning controller is always a few ticks
            # behind, so a recent one resumes lockstep (applied to the current tick).
            return
        tau = self._command_to_tau(msg)
        self.last_cmd_wall = time.monotonic()
        self.cmd_stamp = stamp
        if self.deadlines is not None:
            self.deadlines.command(stamp, self.last_cmd_wall)
        if not self.first_command:
            self.first_command = True
            self.get_logger().info("first command received: stepping")
        if self.damping:
            self.damping = False
            self.get_logger().info(
                f"commands are back: damping released at t = {now_ns * 1e-9:.3f} s (sim)")
        self.tau = tau
        if self.lockstep:
            self._step(tau)

    def _on_realtime_tick(self) -> None:
        if not self.first_command or self.stopped:
            return
        if self.damping:
            return  # the watchdog steps while damping
        self._step(self.tau, self.cmd_stamp)

    def _on_watchdog(self) -> None:
        now = time.monotonic()
        if self.stopped:
            return
        if not self.first_command:
            if now - self.last_pub_wall >= self.p["resend_period"]:
                self._publish()
            return
        if not self.damping and now - self.last_cmd_wall > self.p["command_timeout"]:
            self.damping = True
            self.get_logger().error(
                f"no /joint_commands for {self.p['command_timeout']:.2f} s (wall): applying "
                f"joint damping kd={self.p['damping_kd']:.0f} N m s/rad and stepping in real "
                "time until commands return")
            self._damp_next = now
        if self.damping:
            # Real-time pacing while damped: catch up on whole control periods, at most one
            # watchdog period's worth per call. A sim slower than real time (a loaded
            # machine) drops the backlog instead of looping here for ever: it must still
            # serve /joint_commands (to resume) and SIGINT.
            period = self.period_ns * 1e-9
            burst = int(math.ceil(self.watchdog_period / period)) + 1
            while self._damp_next <= now and not self.stopped and burst > 0:
                self._step(None)
                self._damp_next += period
                burst -= 1
            if self._damp_next <= now:
                self._damp_next = now + period

    def _on_disturbance(self, msg: WrenchStamped) -> None:
        f, t = msg.wrench.force, msg.wrench.torque
        force = np.array([f.x, f.y, f.z])
        torque = np.array([t.x, t.y, t.z])
        if not (np.all(np.isfinite(force)) and np.all(np.isfinite(torque))):
            self._warn_once("dist_nan", "/disturbance with NaN/inf rejected (reported once)")
            return
        if np.linalg.norm(force) > self.p["disturbance_max_force"]:
            self._warn_once("dist_max",
                            f"/disturbance of {np.linalg.norm(force):.0f} N exceeds "
                            f"disturbance_max_force={self.p['disturbance_max_force']:.0f} N: "
                            "rejected (reported once)")
            return
        if np.linalg.norm(torque) > self.p["disturbance_max_torque"]:
            self._warn_once("dist_max_torque",
                            f"/disturbance of {np.linalg.norm(torque):.0f} N m exceeds "
                            f"disturbance_max_torque={self.p['disturbance_max_torque']:.0f} "
                            "N m: rejected (reported once)")
            return
        if len(self.pending_push) >= self.p["disturbance_max_pending"]:
            self._warn_once("dist_pending",
                            f"{len(self.pending_push)} pushes already queued "
                            f"(disturbance_max_pending): /disturbance rejected (reported once)")
            return
        start = max(stamp_to_ns(msg.header.stamp), self.tick * self.period_ns)
        self.pending_push.append((start, force, torque))
        self.pending_push.sort(key=lambda x: x[0])

    def _on_estop(self, req: SetBool.Request, resp: SetBool.Response) -> SetBool.Response:
        """Engage (true) or release (false) the e-stop; the answer names the tick."""
        t = self.tick * self.period_ns * 1e-9
        if req.data:
            new = self.gate.engage(self.tick)
            resp.message = (f"e-stop engaged at t = {t:.3f} s (tick {self.tick}): joint "
                            f"damping kd={self.p['damping_kd']:.0f} N m s/rad from the step "
                            "of this tick until released" if new else
                            f"e-stop already engaged since tick {self.gate.estop_tick}")
        else:
            new = self.gate.release()
            resp.message = (f"e-stop released at t = {t:.3f} s (tick {self.tick}): commands "
                            "act again" if new else "e-stop was not engaged")
        if new:
            self.get_logger().warning(resp.message)
            self.pub_estop.publish(Bool(data=self.gate.estop))
        resp.success = True
        return resp

    def _on_release(self, _req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        try:
            self.core.release_pendulum()
            resp.success, resp.message = True, "pendulum released"
        except (RuntimeError, ValueError) as exc:
            resp.success, resp.message = False, str(exc)
        return resp

    # ----------------------------------------------------------------- realtime stats
    def _on_realtime_stats(self) -> None:
        if self.deadlines is None or self.deadlines.start is None:
            return
        snap = self.deadlines.snapshot(time.monotonic())
        msg = DiagnosticStatus()
        msg.name = "sim: realtime control deadlines"
        msg.hardware_id = "scalf_sim"
        msg.level = DiagnosticStatus.OK if snap.missed_fraction < 0.01 else DiagnosticStatus.WARN
        msg.message = _deadline_text(snap)
        msg.values = [KeyValue(key=k, value=v) for k, v in snapshot_to_pairs(snap)]
        self.pub_rt.publish(msg)

    def destroy_node(self) -> None:
        """Log the realtime deadline totals and close the viewer, then destroy."""
        if self.deadlines is not None and self.deadlines.start is not None:
            snap = self.deadlines.snapshot(time.monotonic())
            print(f"[sim] realtime totals: {_deadline_text(snap)}", flush=True)
        bad = {k: n for k, n in self.gate.rejected.items() if n}
        if bad:
            print(f"[sim] /joint_commands rejected (ticks damped): "
                  f"{', '.join(f'{k} {n}' for k, n in bad.items())}", flush=True)
        if self.viewer is not None:
            try:
                self.viewer.close()
            except Exception:  # noqa: BLE001 - the window may already be gone
                pass
            # The viewer's render thread must end before GLFW's atexit terminate runs
            # (otherwise the process segfaults at exit).
            for t in self.viewer_threads:
                t.join(timeout=3.0)
            self.viewer = None
        super().destroy_node()

    # ----------------------------------------------------------------- viewer
    def _open_viewer(self) -> None:
        if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            self.get_logger().warning("viewer:=true but there is no display (DISPLAY and "
                                      "WAYLAND_DISPLAY are unset): running headless")
            return
        import threading

        before = set(threading.enumerate())
        try:
            import mujoco.viewer

            self.viewer = mujoco.viewer.launch_passive(
                self.core.model, self.core.data, show_left_ui=False, show_right_ui=False)
        except Exception as exc:  # noqa: BLE001 - GLFW/OpenGL problems: stay headless
            self.get_logger().warning(f"could not open the MuJoCo viewer ({exc}): running "
                                      "headless")
            self.viewer = None
            return
        self.viewer_threads = [t for t in threading.enumerate() if t not in before]
        self.get_logger().info("MuJoCo passive viewer open (close its window to detach)")

    def _sync_viewer(self) -> None:
        now = time.monotonic()
        if now < self.viewer_next:
            return
        self.viewer_next = now + 1.0 / self.p["viewer_rate"]
        if not self.viewer.is_running():
            self.get_logger().info("viewer window closed: continuing headless")
            self.viewer = None
            return
        self.viewer.sync()

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self.warned:
            self.warned.add(key)
            self.get_logger().warning(text)


def _deadline_text(s: DeadlineSnapshot) -> str:
    """One line: deadlines since the first realtime step, latency of the last window."""
    ms = 1e3
    return (f"{s.wall:.1f} s wall, {s.periods} periods, {s.steps} steps "
            f"({s.steps / s.periods if s.periods else 0.0:.2f}x real time); missed "
            f"{s.missed} ({100 * s.missed_fraction:.2f} %): {s.one_late} steps with the "
            f"previous tick's command, {s.older} older, {s.damped} damped, "
            f"{max(0, s.periods - s.steps)} periods not stepped; round trip (last window) "
            f"p50 {ms * s.latency_p50:.2f} ms, p99 {ms * s.latency_p99:.2f} ms, max "
            f"{ms * s.latency_max:.2f} ms")


def main(args: list[str] | None = None) -> None:
    """Entry point: `ros2 run scalf_sim sim`."""
    run_node(SimNode, spin_events, args)


if __name__ == "__main__":
    main()
