"""In-process harness: the sim core and every controller core in one process, no DDS.

The data flow is the ROS graph's, tick for tick (docs/architecture.md, "Timing"):

    tick k:  sensors_k = sim readings at t_k
             est_k     = estimator(sensors_k)                      (/odom, /torso_state)
             tau_k     = vmc(est_k, joints_k, gait_{k-1}, targets_{k-1})  (/joint_commands)
             gait_k    = fsm(contacts_k, est_k)                    (off the critical path)
             targets_k = planner(gait_k, est_k)
             sim.step(tau_k)

The values cross the nodes' own message converters: the estimate is filled into a
/torso_state (`scalf_estimator.torso_state_msg`) and read by the FSM's, the planner's
(`scalf_gait_fsm.odom_state_msg`) and the VMC's (`scalf_vmc.bridge`) converters; /gait_state
and /leg_targets go through theirs both ways (`scalf_gait_fsm.gait_state_msg`,
`scalf_planner.leg_targets_msg`), then the VMC's `scalf_vmc.gait_inputs`. So a run here and
the same run over ROS give the same trajectory. Used for tuning and fast tests.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from scalf_description.params import RobotParams, load_robot_params
from scalf_description.kinematics import LegKinematics
from scalf_gait_fsm.gait_config import load_gait_fsm_config
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_state_msg import fill_gait_state_msg, gait_state_from_msg
from scalf_gait_fsm.odom_state_msg import odom_state_from_msg
from scalf_msgs.msg import (
    GaitState as GaitStateMsg, LegTargets as LegTargetsMsg, TorsoState as TorsoStateMsg)
from scalf_gait_fsm.terrain_ahead import TerrainAhead, load_terrain_ahead_config
from scalf_planner.leg_targets_msg import fill_leg_targets_msg, leg_targets_from_msg
from scalf_planner.planner_core import PlannerCore, load_planner_config
from scalf_estimator.contacts import ContactDebounce, contact_trust
from scalf_estimator.estimator_config import (
    EstimatorNodeParams, load_estimator_config, load_estimator_node_params)
from scalf_estimator.estimator_core import EstimatorCore
from scalf_estimator.torso_state_msg import fill_torso_state_msg
from scalf_sim.profile import SimProfile, load_profile
from scalf_sim.sim_core import SimCore
from scalf_sim.sim_params import load_sim_node_params
from scalf_vmc.bridge import FallResponse, StandSupervisor, torso_estimate_from_msg
from scalf_vmc.gait_inputs import VmcGaitInputs
from scalf_vmc.interfaces import TorsoTargets, VmcFootTargets
from scalf_vmc.vmc_core import VmcCore, VmcNodeParams, load_vmc_node_params


@dataclass
class TickLog:
    """What one tick produced (ground truth for evaluation only)."""

    t: float
    gt_position: np.ndarray
    gt_quat: np.ndarray
    gt_vel_world: np.ndarray
    est_position: np.ndarray
    est_vel_world: np.ndarray
    contact: np.ndarray      # (4,) true contact flags (evaluation)
    forces: np.ndarray       # (4, 3) true ground reaction forces on the feet, world [N]
    tau: np.ndarray
    qp_status: str = ""
    solve_time_us: float = 0.0
    gt_ang_vel_body: np.ndarray = field(default_factory=lambda: np.zeros(3))
    extra: dict[str, Any] = field(default_factory=dict)
    est_quat: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0, 0.0]))  # wxyz
    est_ready: bool = True   # the estimator node publishes /odom from then on
    est_height: float = float("nan")   # /torso_state height_above_ground [m]


class InProcessHarness:
    """SimCore + EstimatorCore + VmcCore (+ gait FSM and planner when given)."""

    def __init__(self, world: str = "flat", world_params: dict | None = None,
                 robot: RobotParams | None = None, control_rate: float | None = None,
                 physics_rate: float | None = None, spawn: str | None = None,
                 spawn_drop: float | None = None, imu_noise: dict | None = None, seed: int = 0,
                 profile: str | SimProfile = "ideal", profile_file: str | None = None,
                 estimator_node_params: EstimatorNodeParams | None = None,
                 vmc_node_params: VmcNodeParams | None = None) -> None:
        """control_rate, physics_rate, spawn, spawn_drop: None: the values of scalf_sim's
        installed config/sim.yaml, as the sim node loads them; imu_noise: SimCore's keys
        (gyro_std, ...), each replacing that file's value.
        profile: the sim profile, 'ideal', 'realistic' (the numbers of scalf_sim's
        config/sim.yaml, or of `profile_file`, as the sim node loads them) or a SimProfile;
        the VMC runs with its config/vmc.<profile name>.yaml if it has one.
        estimator_node_params, vmc_node_params: the estimator's and the VMC node's own
        parameters (contact debounce and trust; stand, crouch and stand-up); None: those of
        their installed config files, as the nodes load them."""
        sp = load_sim_node_params()
        control_rate = sp.control_rate if control_rate is None else control_rate
        physics_rate = sp.physics_rate if physics_rate is None else physics_rate
        spawn = sp.spawn if spawn is None else spawn
        spawn_drop = sp.spawn_drop if spawn_drop is None else spawn_drop
        self.robot = robot or load_robot_params()
        self.dt = 1.0 / control_rate
        self.period_ns = int(round(1e9 / control_rate))
        self.control_rate = control_rate
        noise = sp.imu_noise()
        noise.update(imu_noise or {})
        self.sim = SimCore(world, world_params or {}, self.robot, physics_dt=1.0 / physics_rate,
                           control_dt=1.0 / control_rate, imu_noise=noise, seed=seed,
                           spawn=spawn, spawn_drop=spawn_drop,
                           profile=load_profile(profile, profile_file))
        self.est = EstimatorCore(self.robot, load_estimator_config())
        self.vmc = VmcCore(self.robot, self._vmc_gains(self.sim.profile.name))
        self.estimator_node_params = estimator_node_params or load_estimator_node_params()
        self.vmc_node_params = vp = vmc_node_params or load_vmc_node_params()
        self.supervisor = StandSupervisor(self.robot, vp.prestart_kp, vp.prestart_kd,
                                          vp.fall_kp, vp.fall_kd)
        self.fall = FallResponse(self.supervisor, vp.standup_time)
        self.debounce = ContactDebounce(self.estimator_node_params.contact_debounce_ticks)
        self.tick_index = 0
        self.pushes: list[tuple[int, np.ndarray, float, np.ndarray]] = []
        self.torso_targets: TorsoTargets | None = None
        self.kin = LegKinematics(self.robot)
        self.fsm = GaitFsm(load_gait_fsm_config())
        self.planner = PlannerCore(self.robot, load_planner_config())
        # the gait_fsm node's converter of /terrain_range
        self.terrain_ahead = TerrainAhead.from_robot(load_terrain_ahead_config(), self.robot)
        self.request: str | None = None  # None: no gait FSM / planner in the loop (stand)
        self._request_sent: str | None = None  # passed to the FSM once per change, as the
        # node passes each /gait_request message once
        self.cmd_vel = (0.0, 0.0, 0.0)
        self.gait = None      # gait state of the previous tick (the FSM's output)
        self.targets = None   # leg targets of the previous tick (the planner's output)
        self.gait_wire = None     # the same after their message converters (tick)
        self.targets_wire = None
        self._gait_msg, self._targets_msg = GaitStateMsg(), LegTargetsMsg()
        self._ts_msg = TorsoStateMsg()
        self.vmc_gait_inputs = VmcGaitInputs()

    def _vmc_gait_inputs(self) -> tuple[tuple[bool, ...], VmcFootTargets | None,
                                        TorsoTargets | None]:
        """What the VMC node makes of /gait_state and /leg_targets of tick k-1 (the same
        `VmcGaitInputs` on the same converted messages)."""
        if self.gait is None or self.targets is None:
            return (True,) * 4, None, self.torso_targets
        return self.vmc_gait_inputs(self.gait_wire, self.targets_wire)

    @staticmethod
    def _vmc_gains(profile: str) -> Any:
        """The VMC's gains on the profile's robot: vmc.yaml, with its vmc.<profile>.yaml if
        the VMC has one (the scenario runners' second --params-file)."""
        from scalf_tools.scenario.inprocess_setup import profile_vmc_gains

        return profile_vmc_gains(profile)

    def push(self, t: float, force: np.ndarray, duration: float,
             torque: np.ndarray | None = None) -> None:
        """Schedule a torso push (world frame, force [N], torque [N m]) at sim time t: from
        the first tick at or after t, as the sim node applies a /disturbance."""
        self.pushes.append((int(round(t * 1e9)), np.asarray(force, float), duration,
                            np.zeros(3) if torque is None else np.asarray(torque, float)))

    def tick(self) -> TickLog:
        """Run one control tick (see the module docstring)."""
        t_ns = self.tick_index * self.period_ns
        t = t_ns * 1e-9
        q, qd, eff = self.sim.joint_state()
        quat, gyro, acc = self.sim.imu()
        contacts = self.sim.foot_contacts()
        # dt exactly as the nodes compute it from stamps
        dt = self.period_ns * 1e-9 if self.tick_index else 1.0 / self.control_rate
        contact = self.debounce.update(contacts.contact)
        ep = self.estimator_node_params
        trust = contact_trust(contacts.force[:, 2], contact, ep.trust_force_low,
                              ep.trust_force_high)
        out = self.est.update(t, dt, quat, gyro, acc, q, qd, contact, trust,
                              imu_stamp=t, contact_raw4=contacts.contact)
        # /torso_state as the estimator node fills it, read by each consumer's converter
        ts = fill_torso_state_msg(self._ts_msg, out)
        rep = None
        fallen = bool(self.gait is not None and self.gait.fallen)
        self.fall.update(fallen, q)
        if self.fall.active:
            tau = self.supervisor.crouch(q, qd)
        elif out.ready and not self.supervisor.ramping:
            state = torso_estimate_from_msg(ts)
            stance, legs, torso = self._vmc_gait_inputs()
            tau, rep = self.vmc.compute(state, q, qd, stance, legs, torso, dt, effort12=eff)
        else:
            tau = self.supervisor.hold(q, qd, dt)
        terrain = None  # the FSM's terrain reading (scalf_gait_fsm.terrain_ahead)
        if self.request is not None and out.ready:
            # the reading as the sim node publishes it: not finite -> inf, and float32
            # (sensor_msgs/Range.range)
            rng = self.sim.terrain_range()
            rng = float(np.float32(rng)) if math.isfinite(rng) else math.inf
            o = ts.orientation   # as the gait_fsm node reads /torso_state
            terrain = self.terrain_ahead.update(t, rng, (o[3], o[0], o[1], o[2]),
                                                ts.height_above_ground, ts.terrain_pitch)
            odom = odom_state_from_msg(ts, terrain)
            request = None if self.request == self._request_sent else self.request
            self._request_sent = self.request
            self.gait = self.fsm.step(t, dt, tuple(bool(c) for c in contacts.contact),
                                      request, self.cmd_vel, odom)
            # the planner and the VMC see these as their subscribers do: each through its
            # message converter, both ways (what a message does not carry is lost here too)
            self.gait_wire = gait_state_from_msg(fill_gait_state_msg(self._gait_msg, self.gait),
                                                 t)
            self.targets = self.planner.step(
                self.gait_wire, odom_state_from_msg(ts, None, self.kin.foot_in_body_all(q)))
            self.targets_wire = leg_targets_from_msg(
                fill_leg_targets_msg(self._targets_msg, self.targets), t)
        for when, force, duration, torque in [p for p in self.pushes if p[0] <= t_ns]:
            self.sim.apply_disturbance(force, torque, duration)
        self.pushes = [p for p in self.pushes if p[0] > t_ns]
        gt = self.sim.ground_truth()
        # evaluation: the true contacts (the ideal sensor reads them as they are)
        true_fc = contacts if self.sim.profile.is_ideal else self.sim.true_foot_contacts()
        log = TickLog(t=t, gt_position=np.array(gt.position), gt_quat=np.array(gt.quat),
                      gt_vel_world=np.array(gt.lin_vel_world),
                      est_position=np.array(out.position), est_vel_world=np.array(
                          out.velocity_world), contact=np.array(true_fc.contact),
                      forces=np.array(true_fc.force), tau=np.array(tau),
                      qp_status=rep.qp_status if rep else "",
                      solve_time_us=rep.solve_time_us if rep else 0.0,
                      gt_ang_vel_body=np.array(gt.ang_vel_body),
                      extra={"gait": self.gait, "terrain": terrain},
                      est_quat=np.array(out.quat_wxyz), est_ready=bool(out.ready),
                      est_height=float(ts.height_above_ground))
        self.sim.step_control(tau)
        self.tick_index += 1
        return log

    def run(self, seconds: float, on_tick: Callable[[TickLog], None] | None = None
            ) -> list[TickLog]:
        """Run for `seconds` of sim time; return the per-tick logs."""
        logs = []
        for _ in range(int(round(seconds / self.dt))):
            log = self.tick()
            if on_tick is not None:
                on_tick(log)
            logs.append(log)
        return logs
