"""VmcCore: the stance + swing virtual model controller of paper §2.3 (no rclpy).

Per tick: attitude from the estimated quaternion -> torso virtual wrench (eq. 10, frame H)
-> b = wrench + gravity compensation (eq. 9) in the QP frame -> ProxSuite force
distribution over the stance feet (eq. 11) -> stance torques tau = -J^T f (f = ground
reaction on the robot, see leg_control.py) plus the leg spring-damper tau = J^T f_spring
(eq. 12-13) -> clamp to the robot's torque limits.

The COM of the lumped model is the torso centre B (paper §2.3.1; legs massless), with the
total mass (torso + legs) carried by the stance feet.

Gain ramps (§2.3.3): when a leg's stance flag changes, its LegGains ramp linearly over
`touchdown_ramp_time` (swing -> stance: the spring fades to the stance gains while the
foot's QP f_z range opens from f_min to f_max) or `liftoff_ramp_time` (stance -> swing:
the foot leaves the QP at once, its spring ramps from the stance to the swing gains). A leg
flagged False in `ramp_mask4` switches without a ramp (e.g. on a timed, on-schedule
transition; the paper ramps on early touch-down / lift-off).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_description.config_loader import (
    config_from_mapping, params_section, read_params_file, required_config)
from scalf_description.kinematics import LegKinematics
from scalf_description.params import RobotParams, package_config
from scalf_vmc.interfaces import Attitude, TorsoEstimate, TorsoTargets, VmcFootTargets
from scalf_vmc.actuator_comp import TorqueLead, TorqueLoop
from scalf_vmc.leg_control import (
    GainRamp,
    LegGains,
    clamp_torques,
    stance_torque,
    swing_force,
    swing_torque,
)
from scalf_vmc.qp import (
    FRAME_BODY,
    FRAME_YAW,
    ForceDistributionQP,
    QpParams,
    gravity_compensation,
)
from scalf_vmc.wrench import TorsoFeedback, TorsoGains, virtual_wrench

__all__ = [
    "TorsoEstimate", "TorsoTargets", "VmcCore", "VmcFootTargets", "VmcGains", "VmcNodeParams",
    "VmcReport", "load_vmc_gains", "load_vmc_node_params", "vmc_gains_from_dict",
]

_PACKAGE = "scalf_vmc"


@dataclass
class VmcGains:
    """All VMC parameters. Defaults = config/vmc.yaml (which explains each value)."""

    torso: TorsoGains = field(default_factory=TorsoGains)
    qp: QpParams = field(default_factory=QpParams)
    swing_kp: tuple[float, ...] = (5000.0, 5000.0, 8000.0)  # eq. 12 k_px, k_py, k_pz
    swing_kd: tuple[float, ...] = (200.0, 250.0, 200.0)  # eq. 12 k_dx, k_dy, k_dz
    stance_kp: tuple[float, ...] = (0.0, 0.0, 0.0)  # leg spring in stance (§2.3.3 target)
    stance_kd: tuple[float, ...] = (0.0, 0.0, 0.0)
    touchdown_ramp_time: float = 0.05  # §2.3.3 swing -> stance ramp [s]
    liftoff_ramp_time: float = 0.03  # §2.3.3 stance -> swing ramp [s]
    qp_frame: str = FRAME_YAW  # "yaw" (H) or "body" (paper eq. 9)
    # Stand only (4 stance feet, no swing targets): velocity target toward the support
    # centre, v_d += k_c * (mean foot xy relative to B, frame H). Not in the paper. [1/s]
    stand_center_gain: float = 2.0
    # Not in the paper: the friction pyramid (and f_z bounds) of the "yaw" QP frame follow
    # the estimated ground slope (TorsoEstimate.terrain_pitch) beyond this deadband, instead of
    # world z. [rad]; a negative value turns it off.
    terrain_cone_deadband: float = 0.05
    # On a slope the pyramid (in the terrain frame) widens along the slope and narrows
    # across it, still inscribed in the friction cone: (mu_x, mu_y) goes from (mu, mu) to
    # these over terrain_mu_blend of slope beyond the deadband. [-], [-], [rad]
    terrain_mu_x: float = 0.74
    terrain_mu_y: float = 0.28
    terrain_mu_blend: float = 0.15
    # Not in the paper: lead filter on the torque commands against the actuators' lag
    # (actuator_comp.TorqueLead): nominal time constant T [s] (0 = off) and ratio a [-].
    actuator_lead_time: float = 0.0
    actuator_lead_ratio: float = 0.2
    # Not in the paper: torque loop on the measured joint effort (actuator_comp.TorqueLoop),
    # u = tau + K (tau - effort), K per leg by its stance flag. [-], [-]; 0 = off
    torque_loop_gain_stance: float = 0.0
    torque_loop_gain_swing: float = 0.0

    def validate(self) -> None:
        """Raise ValueError on inconsistent values."""
        self.qp.validate()
        for name in ("swing_kp", "swing_kd", "stance_kp", "stance_kd"):
            v = getattr(self, name)
            if len(v) != 3 or any(not (x >= 0.0 and math.isfinite(x)) for x in v):
                raise ValueError(f"{name} must be 3 finite numbers >= 0, got {v}")
        if self.touchdown_ramp_time < 0.0 or self.liftoff_ramp_time < 0.0:
            raise ValueError("ramp times must be >= 0")
        if not (math.isfinite(self.stand_center_gain) and self.stand_center_gain >= 0.0):
            raise ValueError("stand_center_gain must be finite and >= 0")
        if not math.isfinite(self.terrain_cone_deadband):
            raise ValueError("terrain_cone_deadband must be finite")
        if not (math.isfinite(self.actuator_lead_time) and self.actuator_lead_time >= 0.0):
            raise ValueError(f"actuator_lead_time must be >= 0, got {self.actuator_lead_time}")
        for name in ("torque_loop_gain_stance", "torque_loop_gain_swing"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {v}")
        if not (math.isfinite(self.actuator_lead_ratio) and 0.0 < self.actuator_lead_ratio <= 1):
            raise ValueError(f"actuator_lead_ratio must be in (0, 1], got "
                             f"{self.actuator_lead_ratio}")
        for name in ("terrain_mu_x", "terrain_mu_y", "terrain_mu_blend"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f"{name} must be finite and > 0, got {v}")
        if self.qp_frame not in (FRAME_YAW, FRAME_BODY):
            raise ValueError(f"qp_frame must be {FRAME_YAW!r} or {FRAME_BODY!r}")
        for f in fields(self.torso):
            v = getattr(self.torso, f.name)
            if not (math.isfinite(v) and v >= 0.0):
                raise ValueError(f"torso.{f.name} must be finite and >= 0, got {v}")


def vmc_gains_from_dict(d: Mapping[str, Any], where: str = "<dict>") -> VmcGains:
    """VmcGains from the `vmc:` mapping or a whole parameter file (`/**` or `/vmc`, then
    `ros__parameters`, then `vmc`). Unknown keys are errors (they are typos)."""
    d = params_section(d, ("/**", "/vmc"), where=where)
    if isinstance(d.get("vmc"), Mapping):
        d = d["vmc"]
    g = config_from_mapping(VmcGains, d, label=where, prefix="vmc.", check=False)
    try:
        g.validate()
    except ValueError as e:
        raise ValueError(f"{where}: {e}") from None
    return g


def default_vmc_yaml() -> Path:
    """Installed share/scalf_vmc/config/vmc.yaml if found, else the source-tree file."""
    return package_config(_PACKAGE, "vmc.yaml", __file__)


def load_vmc_gains(path: str | Path | None = None) -> VmcGains:
    """Load VmcGains from a vmc.yaml parameter file (default: default_vmc_yaml())."""
    p, data = read_params_file(path, default_vmc_yaml, "VMC parameter file")
    return vmc_gains_from_dict(data, where=str(p))


@dataclass(frozen=True)
class VmcNodeParams:
    """The VMC node's own parameters in config/vmc.yaml (beside `vmc:`): its
    `scalf_vmc.bridge.StandSupervisor` and `FallResponse`."""

    prestart_kp: float   # joint PD hold before the estimator is ready [N m/rad]
    prestart_kd: float   # ... [N m s/rad]
    fall_kp: float       # fall behaviour: soft joint PD toward the crouch pose [N m/rad]
    fall_kd: float       # fall behaviour: joint damping [N m s/rad]
    standup_time: float  # joint PD stand-up ramp from the current pose [s, sim]


def load_vmc_node_params(path: str | Path | None = None) -> VmcNodeParams:
    """The node's own parameters of a vmc.yaml parameter file (default: default_vmc_yaml())."""
    p, data = read_params_file(path, default_vmc_yaml, "VMC parameter file")
    return required_config(VmcNodeParams, params_section(data, ("/**", "/vmc"), where=str(p)),
                           label=str(p))


@dataclass
class VmcReport:
    """Diagnostics of one `VmcCore.compute` (fresh arrays, safe to keep)."""

    wrench: np.ndarray  # (6,) eq. 10 virtual wrench in H [N, N m]
    b: np.ndarray  # (6,) QP target (wrench + gravity compensation), as solved
    frame: str  # QP frame: "yaw" or "body"
    # (4, 3) foot positions relative to the COM, as solved [m]. "As solved": on a slope
    # ("yaw" frame beyond terrain_cone_deadband) in the terrain frame, else the QP frame.
    feet: np.ndarray
    forces: np.ndarray  # (4, 3) ground reaction on the robot, QP frame (H for "yaw") [N]
    forces_body: np.ndarray  # (4, 3) the same in the body (= leg) frame [N]
    swing_forces: np.ndarray  # (4, 3) eq. 12 spring-damper forces, leg frame [N]
    qp_status: str
    solver_status: str
    solve_time_us: float
    qp_total_time_us: float
    iterations: int
    residual: float
    fallback_count: int
    stance_mask: tuple[bool, ...]
    force_weight: np.ndarray  # (4,) ramped QP capacity per leg
    tau_unclamped: np.ndarray  # (12,)
    clamped: np.ndarray  # (12,) bool
    n_clamped: int
    roll: float
    pitch: float
    yaw: float


class VmcCore:
    """Stance force distribution + swing control for the four legs (module docstring)."""

    def __init__(self, robot_params: RobotParams, gains: VmcGains | None = None) -> None:
        self.params = robot_params
        self.gains = gains if gains is not None else VmcGains()
        self.gains.validate()
        g = self.gains
        self.kin = LegKinematics(robot_params)
        self.mass = float(robot_params.total_mass)
        self.gravity = float(robot_params.gravity)
        self.stand_height = float(robot_params.stand_height)
        self.tau_limits = np.array(robot_params.torque_limits, dtype=float)
        self.home_feet = np.array(robot_params.stand_foot_positions, dtype=float)
        self.hips = np.array(robot_params.hip_positions, dtype=float)
        self.qp = ForceDistributionQP(g.qp)
        self.swing_gains = LegGains(np.array(g.swing_kp, float), np.array(g.swing_kd, float),
                                    0.0)
        self.stance_gains = LegGains(np.array(g.stance_kp, float),
                                     np.array(g.stance_kd, float), 1.0)
        self.ramps = [GainRamp(self.swing_gains) for _ in range(4)]
        self._mask: list[bool] | None = None
        self._default_torso = TorsoTargets()
        self._att = Attitude()
        self._fb = TorsoFeedback()
        self._wrench = np.zeros(6)
        self._wq = np.zeros(6)
        self._b = np.zeros(6)
        self._b_static = np.zeros(6)
        self._feet_leg = np.zeros((4, 3))
        self._feet_body = np.zeros((4, 3))
        self._feet_qp = np.zeros((4, 3))
        self._forces_body = np.zeros((4, 3))
        self._f_spring = np.zeros((4, 3))
        self._weights = np.zeros(4)
        self._tau = np.zeros(12)
        self._tmp3 = np.zeros(3)
        self._v = np.zeros(3)
        self._rt = np.eye(3)  # H -> terrain frame T of the QP: v_T = R^T v_H (pitch only)
        self._rt_pitch = 0.0
        self._forces_h = np.zeros((4, 3))
        self._vint = np.zeros(3)  # integral of the (vx, vy, yaw rate) error, H [m, rad]
        self.lead = TorqueLead(g.actuator_lead_time, g.actuator_lead_ratio)
        self.torque_loop = TorqueLoop(g.torque_loop_gain_stance, g.torque_loop_gain_swing)

    def reset(self) -> None:
        """Forget the stance history (the next compute() sets the gains without a ramp) and
        the velocity integral."""
        self._mask = None
        self._vint[:] = 0.0
        self.lead.reset()

    def _velocity_integral(self, tg: TorsoTargets, fb: TorsoFeedback, mask: list[bool],
                           dt: float) -> None:
        """Integrals of the horizontal velocity and yaw-rate errors, added to the wrench
        (frame H).

        Only stance feet can apply it, so it integrates while a foot is in stance; it is
        clamped to +-i_max and scaled like the other velocity terms. It removes the static
        velocity error that the paper reports in §3.1 (Fig. 8)."""
        gt = self.gains.torso
        if any(mask) and dt > 0.0:
            self._vint[0] += dt * (tg.vx - fb.vx)
            self._vint[1] += dt * (tg.vy - fb.vy)
            self._vint[2] += dt * (tg.yaw_rate - fb.yaw_rate)
            for i, k, i_max in ((0, gt.k_ix, gt.i_max), (1, gt.k_iy, gt.i_max),
                                (2, gt.k_iomega, gt.i_max_yaw)):
                lim = i_max / k if k > 0.0 else 0.0
                self._vint[i] = min(lim, max(-lim, self._vint[i]))
        sc = tg.velocity_force_scale
        self._wrench[0] += sc * gt.k_ix * self._vint[0]
        self._wrench[1] += sc * gt.k_iy * self._vint[1]
        self._wrench[5] += gt.k_iomega * self._vint[2]

    def compute(
        self,
        state: TorsoEstimate,
        joint_q12: np.ndarray,
        joint_qd12: np.ndarray,
        stance_mask4: Sequence[bool],
        leg_targets: VmcFootTargets | None = None,
        torso_targets: TorsoTargets | None = None,
        dt: float = 0.0,
        ramp_mask4: Sequence[bool] | None = None,
        effort12: np.ndarray | None = None,
    ) -> tuple[np.ndarray, VmcReport]:
        """One control tick. Returns (tau12 [N m] in JOINT_NAMES order, report).

        joint_q12/qd12: JOINT_NAMES order; stance_mask4: RF LF RH LH; leg_targets: None ->
        hold the stand foot positions; torso_targets: None -> stand at H_s, level, still;
        dt: time since the previous tick [s] (drives the gain ramps); effort12: the measured
        joint torques [N m] (JOINT_NAMES order) the torque loop closes on (None: open loop).
        Raises ValueError on a zero or non-finite quaternion or a bad effort reading."""
        g = self.gains
        q = np.asarray(joint_q12, dtype=float).reshape(4, 3)
        qd = np.asarray(joint_qd12, dtype=float).reshape(4, 3)
        mask = [bool(stance_mask4[i]) for i in range(4)]
        tg = self._default_torso if torso_targets is None else torso_targets
        self._update_ramps(mask, dt, ramp_mask4)

        att = self._att.update(state.quat_wxyz)
        fb = self._fb.update(state, att)
        r = att.r_rp
        frame = g.qp_frame
        jacs = []
        for i in range(4):
            jac = self.kin.jacobian(i, q[i])
            jacs.append(jac)
            self._feet_leg[i] = self.kin.fk(i, q[i])
        np.add(self.hips, self._feet_leg, out=self._feet_body)
        if all(mask) and leg_targets is None and g.stand_center_gain > 0.0:
            # Stand: steer the torso back over the support centre (frame H).
            centre = r @ self._feet_body.mean(axis=0)
            tg = replace(tg, vx=tg.vx + g.stand_center_gain * centre[0],
                         vy=tg.vy + g.stand_center_gain * centre[1])
        virtual_wrench(g.torso, fb, tg, self.stand_height, out=self._wrench)
        self._velocity_integral(tg, fb, mask, dt)
        gravity_compensation(self.mass, self.gravity, att.roll, att.pitch, frame,
                             out=self._b_static)
        if frame == FRAME_YAW:
            np.matmul(self._feet_body, r.T, out=self._feet_qp)  # p_H = R_rp p_B (rows)
            np.copyto(self._wq, self._wrench)
        else:
            np.copyto(self._feet_qp, self._feet_body)
            np.matmul(self._wrench[:3], r, out=self._wq[:3])  # F_B = R_rp^T F_H
            np.matmul(self._wrench[3:], r, out=self._wq[3:])
        np.add(self._wq, self._b_static, out=self._b)
        tilt = self._terrain_tilt(state) if frame == FRAME_YAW else 0.0
        if tilt != 0.0:
            # The QP in the terrain frame T (z along the ground normal): its friction pyramid
            # and f_z bounds are then about the normal the feet really push on. Rows: x_T =
            # x_H R. The wrench weights S stay diagonal in T (a 30 deg slope moves m g sin 30
            # to S_x = 10 from S_z = 200; the force shrink W / S stays about 1 %).
            rt = self._terrain_rotation(tilt)
            np.matmul(self._feet_qp, rt, out=self._feet_qp)
            for vec in (self._b, self._b_static):
                np.matmul(vec[:3], rt, out=self._tmp3)
                vec[:3] = self._tmp3
                np.matmul(vec[3:], rt, out=self._tmp3)
                vec[3:] = self._tmp3
            a = min(1.0, abs(tilt) / g.terrain_mu_blend)
            mu = g.qp.mu
            mu_xy = (mu + a * (g.terrain_mu_x - mu), mu + a * (g.terrain_mu_y - mu))
        else:
            mu_xy = None
        rep = self.qp.solve(self._feet_qp, mask, self._b, capacity=self._weights,
                            b_static=self._b_static, mu_xy=mu_xy)
        forces_qp = rep.forces
        if tilt != 0.0:
            np.matmul(rep.forces, self._rt.T, out=self._forces_h)  # f_H = R f_T (rows)
            forces_qp = self._forces_h
        if frame == FRAME_YAW:
            np.matmul(forces_qp, r, out=self._forces_body)  # f_B = R_rp^T f_H (rows)
        else:
            np.copyto(self._forces_body, rep.forces)

        tau = self._tau
        for i in range(4):
            gi = self.ramps[i].current
            jac = jacs[i]
            if leg_targets is None:
                p_des, v_des = self.home_feet[i], _ZERO3
            else:
                p_des, v_des = leg_targets.position[i], leg_targets.velocity[i]
            np.matmul(jac, qd[i], out=self._v)
            swing_force(gi.kp, gi.kd, p_des, self._feet_leg[i], v_des, self._v,
                        out=self._f_spring[i])
            swing_torque(jac, self._f_spring[i], out=tau[3 * i:3 * i + 3])
            if mask[i]:
                stance_torque(jac, self._forces_body[i], out=self._tmp3)
                tau[3 * i:3 * i + 3] += self._tmp3
        self.lead.apply(tau, dt)
        self.torque_loop.apply(tau, effort12, mask)
        tau_unclamped = tau.copy()
        clamped = np.zeros(12, dtype=bool)
        n_clamped = clamp_torques(tau, self.tau_limits, clamped)
        report = VmcReport(
            wrench=self._wrench.copy(), b=self._b.copy(), frame=frame,
            feet=self._feet_qp.copy(),
            forces=forces_qp.copy(), forces_body=self._forces_body.copy(),
            swing_forces=self._f_spring.copy(), qp_status=rep.status,
            solver_status=rep.solver_status, solve_time_us=rep.solve_time_us,
            qp_total_time_us=rep.total_time_us, iterations=rep.iterations,
            residual=rep.residual, fallback_count=rep.fallback_count,
            stance_mask=tuple(mask), force_weight=self._weights.copy(),
            tau_unclamped=tau_unclamped, clamped=clamped, n_clamped=n_clamped,
            roll=att.roll, pitch=att.pitch, yaw=att.yaw,
        )
        return tau.copy(), report

    def _terrain_tilt(self, state: TorsoEstimate) -> float:
        """Slope pitch the QP's pyramid follows: terrain_pitch less the deadband, 0 inside
        it (continuous), or 0 when turned off."""
        dead = self.gains.terrain_cone_deadband
        tp = state.terrain_pitch
        if dead < 0.0 or not math.isfinite(tp) or abs(tp) <= dead:
            return 0.0
        return math.copysign(abs(tp) - dead, tp)

    def _terrain_rotation(self, pitch: float) -> np.ndarray:
        """R = Ry(pitch): the terrain frame's axes in H (columns); cached per pitch."""
        if pitch != self._rt_pitch:
            c, s = math.cos(pitch), math.sin(pitch)
            self._rt[0, 0], self._rt[0, 2], self._rt[2, 0], self._rt[2, 2] = c, s, -s, c
            self._rt_pitch = pitch
        return self._rt

    def _update_ramps(self, mask: list[bool], dt: float, ramp_mask4) -> None:
        g = self.gains
        for i in range(4):
            ramp = self.ramps[i]
            if self._mask is None:
                ramp.set(self.stance_gains if mask[i] else self.swing_gains)
            elif mask[i] != self._mask[i]:
                use_ramp = True if ramp_mask4 is None else bool(ramp_mask4[i])
                if mask[i]:
                    ramp.start(self.stance_gains, g.touchdown_ramp_time if use_ramp else 0.0)
                else:
                    # The foot left the ground: its QP capacity drops to 0 at once (a
                    # re-touch ramps it up from 0 again); only the spring gains ramp.
                    ramp.start(self.swing_gains, g.liftoff_ramp_time if use_ramp else 0.0,
                               weight_from=0.0)
            else:
                ramp.step(dt)
            self._weights[i] = ramp.current.force_weight if mask[i] else 0.0
        self._mask = mask


_ZERO3 = np.zeros(3)
_ZERO3.setflags(write=False)
