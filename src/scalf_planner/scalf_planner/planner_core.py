"""Torso and leg planner core of SCalf-III (paper §2.2.2-§2.2.3 eq. 2-6, §2.3.5). No rclpy.

Frames REP-103 (z up). Foot targets are in the leg frames {O_i} (origin on the hip roll
axis, axes parallel to base_link), leg order RF, LF, RH, LH (docs/conventions.md).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_description.config_loader import config_from_mapping, params_section, read_params_file
from scalf_description.params import package_config
from scalf_gait_fsm.gait_timing import Timing, heights_from_velocities

_PACKAGE = "scalf_planner"
_IGNORED_KEYS = frozenset({"use_sim_time", "robot_params_file"})
_EPS = 1e-9


# --------------------------------------------------------------------------- eq. 6


def cubic_segment(y0: Any, yd0: Any, y1: Any, yd1: Any, T: float,
                  t: float) -> tuple[Any, Any]:
    """Eq. 6 (corrected): cubic Hermite segment of duration T, evaluated at t.

    y = k_a t^3 + k_b t^2 + k_c t + k_d with k_d = y0, k_c = yd0,
    k_a = (yd1 T - 2 y1 + yd0 T + 2 y0) / T^3, k_b = (yd1 - 3 k_a T^2 - k_c) / (2 T),
    so y(0) = y0, y'(0) = yd0, y(T) = y1, y'(T) = yd1. t is clipped to [0, T]; T = 0 gives
    (y1, yd1). Works on floats and numpy arrays. Returns (y, dy/dt)."""
    if not T >= 0.0:
        raise ValueError(f"cubic_segment: duration T must be >= 0, got {T}")
    if T <= _EPS:
        return y1, yd1
    t = min(max(t, 0.0), T)
    k_d, k_c = y0, yd0
    k_a = (yd1 * T - 2.0 * y1 + yd0 * T + 2.0 * y0) / T**3
    k_b = (yd1 - 3.0 * k_a * T**2 - k_c) / (2.0 * T)
    y = ((k_a * t + k_b) * t + k_c) * t + k_d
    yd = (3.0 * k_a * t + 2.0 * k_b) * t + k_c
    return y, yd


# --------------------------------------------------------------------------- eq. 3-5


@dataclass(frozen=True)
class ZKeypoints:
    """The 5 z key points of one leg cycle (eq. 3-5) in the leg frame, z up.

    Index 0 touch-down (start of stance), 1 lift-off, 2 end of the withdrawal, 3 top of the
    swing, 4 touch-down (end of swing). t are times from key point 0 [s]; p positions [m];
    v velocities [m/s]."""

    t: tuple[float, float, float, float, float]
    p: tuple[float, float, float, float, float]
    v: tuple[float, float, float, float, float]

    @property
    def t_swing(self) -> float:
        """Swing duration t_4 - t_1 [s]."""
        return self.t[4] - self.t[1]

    def swing_z(self, t_in_swing: float) -> tuple[float, float]:
        """(z, dz/dt) of the swing foot, t_in_swing from lift-off (key point 1), clipped."""
        tau = self.t[1] + min(max(t_in_swing, 0.0), self.t_swing)
        for k in (1, 2, 3):
            if tau <= self.t[k + 1] or k == 3:
                return cubic_segment(self.p[k], self.v[k], self.p[k + 1], self.v[k + 1],
                                     self.t[k + 1] - self.t[k], tau - self.t[k])
        raise AssertionError("unreachable")


def z_keypoints(timing: Timing, z_s: float, H_to: float, H_sh: float, lambda_0: float,
                lambda_1: float, lambda_2: float, lambda_3: float,
                g: float = 9.81) -> ZKeypoints:
    """Eq. 3-5 with the OCR errata (DESIGN.md §3), z up, g > 0 the magnitude of gravity.

    v_z0 = lambda_0 v_td (lambda_0 <= 0, v_td <= 0: the foot retracts at touch-down, active
    buffering), v_z1 = -v_to (the foot on the ground extends while the torso rises),
    v_z2 = lambda_2 v_z1 (lambda_2 <= 0: upward withdrawal), v_z3 = 0, v_z4 = v_z0.
    p_z0 = z_s, p_z1 = z_s - H_to, p_z2 = p_z1 + (v_z2^2 - v_z1^2) / (2 a_w),
    p_z3 = z_s + H_sh, p_z4 = z_s, with the withdrawal acceleration a_w = -lambda_3 g
    (lambda_3 * the paper's g = -9.8; lambda_3 < -1 so the foot accelerates upward in the
    world while the torso is ballistic: a_world = -g (1 + lambda_3) > 0).
    Durations: t_z1 = (v_z2 - v_z1) / a_w (withdrawal), t_z2 = (t_swing - t_z1) lambda_1
    (lift), t_z3 = (t_swing - t_z1) (1 - lambda_1) (drop), t_swing = 1/f - t_stand.
    Raises ValueError on out-of-range parameters."""
    if not (lambda_0 <= 0.0 and lambda_2 <= 0.0):
        raise ValueError(f"z_keypoints: lambda_0 and lambda_2 must be <= 0 (paper: 'minus'),"
                         f" got {lambda_0}, {lambda_2}")
    if not lambda_3 < -1.0:
        raise ValueError(f"z_keypoints: lambda_3 must be < -1 so the withdrawing foot rises "
                         f"in the world during flight, got {lambda_3}")
    if not 0.0 < lambda_1 < 1.0:
        raise ValueError(f"z_keypoints: lambda_1 must be in (0, 1), got {lambda_1}")
    if H_to < 0.0 or H_sh < 0.0 or g <= 0.0:
        raise ValueError(f"z_keypoints: need H_to >= 0, H_sh >= 0, g > 0; got {H_to}, "
                         f"{H_sh}, {g}")
    a_w = -lambda_3 * g
    v0 = timing.v_td * lambda_0
    v1 = -timing.v_to
    v2 = v1 * lambda_2
    p0 = z_s
    p1 = p0 - H_to
    p2 = p1 + (v2 * v2 - v1 * v1) / (2.0 * a_w)
    p3 = p0 + H_sh
    t_z1 = (v2 - v1) / a_w
    rest = timing.t_swing - t_z1
    if rest <= 0.0:
        raise ValueError(f"z_keypoints: withdrawal t_z1 = {t_z1:.4f} s does not fit in the "
                         f"swing t_swing = {timing.t_swing:.4f} s; make lambda_3 more "
                         f"negative")
    t1 = timing.t_stand
    t2 = t1 + t_z1
    t3 = t2 + rest * lambda_1
    t4 = t1 + timing.t_swing
    return ZKeypoints(t=(0.0, t1, t2, t3, t4), p=(p0, p1, p2, p3, p0),
                      v=(v0, v1, v2, 0.0, v0))


# --------------------------------------------------------------------------- eq. 2


def raibert_foot(v_des: Any, v_meas: Any, T: float, k_v: Any) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 2 in x and y: (p^L, v^L) = (v_d T/2 + k_v (v - v_d), -v_d).

    v_des, v_meas: desired and measured velocity of the hip over the ground (x, y) [m/s];
    T: time the foot sweeps under the hip [s]; k_v: velocity gain [s] (scalar or (2,)).
    p^L is the touch-down position relative to the neutral foot position in the leg frame;
    a robot faster than commanded (v > v_d, k_v > 0) steps further forward."""
    vd = np.asarray(v_des, dtype=float)
    vm = np.asarray(v_meas, dtype=float)
    return vd * (0.5 * T) + np.asarray(k_v, dtype=float) * (vm - vd), -vd


def hip_velocity(v_xy: Any, wz: float, hip_xy: Any) -> np.ndarray:
    """Planar velocity of a hip point: v + omega x r = (vx - wz r_y, vy + wz r_x)."""
    v = np.asarray(v_xy, dtype=float)
    r = np.asarray(hip_xy, dtype=float)
    return np.array([v[0] - wz * r[1], v[1] + wz * r[0]])


# --------------------------------------------------------------------------- config


@dataclass
class PlannerConfig:
    """Every parameter of the planner (config/planner.yaml has the same names)."""

    swing_height: float = 0.15          # H_sh [m] (Table 2 H = 0.15 m)
    lambda_0: float = -0.1              # lambda_0, Table 2: touch-down velocity factor
    lambda_1: float = 0.6               # lambda_1, Table 2: lift / drop time split
    lambda_2: float = -1.0              # lambda_2: withdrawal end velocity factor
    lambda_3: float = -3.0              # lambda_3: withdrawal acceleration / g
    k_xv: float = 0.25                  # k_xv [s], eq. 2
    k_yv: float = 0.35                  # k_yv [s], eq. 2 in y
    k_xi: float = 0.0                   # not in eq. 2: placement integral gain in x [-]
    k_yi: float = 0.5                   # not in eq. 2: placement integral gain in y [-]
    placement_integral_max: float = 0.05  # [m] |k_i * integral| limit per axis
    placement_integral_band: float = 0.08  # [m/s] integrate only while |v - v_d| is below
    k_centripetal: float = 1.0          # not in eq. 2: turn placement (h / g) v_d x w_d [-]
    raibert_time: str = "stance"        # T_f of eq. 2: "stance" (t_stand) or "swing"
    placement_freeze_phase: float = 0.8  # swing phase after which the target is frozen
    max_step_x: float = 0.35            # [m] |touch-down x - neutral| limit
    max_step_y: float = 0.20            # [m] |touch-down y - neutral| limit
    k_terrain_pitch: float = 0.7        # torso pitch / virtual slope pitch (§2.3.5)
    terrain_pitch_max: float = 0.55     # [rad] limit of the torso pitch target
    terrain_filter_time: float = 0.3    # [s] first-order filter of the slope estimate
    terrain_min_dx: float = 0.5         # [m] stance feet x spread needed for the slope
    k_swing_pitch: float = 0.6          # swing x offset / (|L_s| sin(IMU pitch)) (§2.3.5)

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> PlannerConfig:
        """From a flat mapping or a parameter file mapping (/**: ros__parameters:).

        Unknown keys raise ValueError."""
        return config_from_mapping(cls, params_section(m), ignore=_IGNORED_KEYS)

    def validate(self) -> None:
        """Raise ValueError on out-of-range values."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and not math.isfinite(v):
                raise ValueError(f"PlannerConfig: {f.name} must be finite")
        if self.raibert_time not in ("stance", "swing"):
            raise ValueError("PlannerConfig: raibert_time must be 'stance' or 'swing'")
        if not 0.0 < self.placement_freeze_phase <= 1.0:
            raise ValueError("PlannerConfig: placement_freeze_phase must be in (0, 1]")
        for name in ("swing_height", "k_xv", "k_yv", "k_xi", "k_yi", "placement_integral_max",
                     "placement_integral_band", "k_centripetal",
                     "max_step_x", "max_step_y",
                     "terrain_pitch_max", "terrain_filter_time", "terrain_min_dx"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"PlannerConfig: {name} must be >= 0")
        # the lambda checks of eq. 3-5, on a trot timing
        z_keypoints(Timing(0.0, 0.3, 0.3, 0.0, 0.0), -0.7, 0.0, self.swing_height,
                    self.lambda_0, self.lambda_1, self.lambda_2, self.lambda_3)


def default_config_path() -> Path:
    """share/scalf_planner/config/planner.yaml if installed, else the source tree's."""
    return package_config(_PACKAGE, "planner.yaml", __file__)


def load_planner_config(path: str | Path | None = None) -> PlannerConfig:
    """Read a planner.yaml (/**: ros__parameters:) into a validated PlannerConfig."""
    return PlannerConfig.from_mapping(read_params_file(path, default_config_path)[1])


# --------------------------------------------------------------------------- output


@dataclass
class LegPlan:
    """Planner output; arrays per leg in the order RF, LF, RH, LH, leg frames {O_i}."""

    t: float                   # time of the gait state [s]
    swing: tuple[bool, bool, bool, bool]  # the foot target applies (leg in swing)
    foot_position: np.ndarray  # (4, 3) [m]; stance legs: current / neutral foot
    foot_velocity: np.ndarray  # (4, 3) [m/s]; stance legs: -(hip velocity), -height_rate
    height: float              # torso height target h_d above the stance feet [m]
    height_rate: float         # dh_d/dt [m/s]
    vx: float                  # forward velocity target [m/s]
    vy: float                  # lateral velocity target [m/s]
    roll: float                # alpha_d [rad]
    pitch: float               # beta_d [rad], REP-103 sign (nose down > 0)
    yaw_rate: float            # omega_d [rad/s]
    roll_rate: float = 0.0     # d alpha_d / dt [rad/s]
    pitch_rate: float = 0.0    # d beta_d / dt [rad/s]
    terrain_pitch: float = 0.0  # filtered virtual-slope pitch, REP-103 sign [rad]
    placement: np.ndarray | None = None  # (4, 2) current touch-down targets x, y [m]


# --------------------------------------------------------------------------- core


@dataclass
class _Swing:
    kp: ZKeypoints
    T: float                   # swing duration of the trajectory [s]
    lift_xy: np.ndarray        # (2,) lift-off position
    z_lift: float = 0.0        # lift-off height (measured, else key point 1)
    tau0: float = 0.0          # x/y segment: start (swing time) ...
    y0: np.ndarray | None = None
    yd0: np.ndarray | None = None
    y1: np.ndarray | None = None
    yd1: np.ndarray | None = None


class PlannerCore:
    """Maps the gait state and the torso state to swing-foot and torso targets."""

    def __init__(self, robot_params: Any, config: PlannerConfig | Mapping[str, Any] | None
                 = None) -> None:
        if config is None:
            config = PlannerConfig()
        elif not isinstance(config, PlannerConfig):
            config = PlannerConfig.from_mapping(config)
        config.validate()
        self.cfg = config
        rp = robot_params
        self.hips = np.array(rp.hip_positions, dtype=float).reshape(4, 3)
        self.neutral = np.array(rp.stand_foot_positions, dtype=float).reshape(4, 3)
        self.z_s = float(rp.leg_stand_z)
        self.H_s = float(rp.stand_height)
        self.g = float(getattr(rp, "gravity", 9.81))
        self.reset()

    def reset(self) -> None:
        """Forget the swing, filter and placement-integral state."""
        self._swing: list[_Swing | None] = [None] * 4
        self._prev_phase = [0.0] * 4
        self._prev_t: float | None = None
        self._vint = np.zeros(2)  # integral of the (vx, vy) error v - v_d, frame H [m]
        self._slope = 0.0
        self._slope_valid = False
        self._half_pos: float | None = None
        self._v_start = 0.0  # torso rate at the start of this half cycle's stance
        self._v_end = 0.0    # planned touch-down rate ending this half cycle

    # ------------------------------------------------------------------ helpers

    def _feet_leg(self, odom: Any) -> np.ndarray | None:
        feet = getattr(odom, "feet_body", None) if odom is not None else None
        if feet is None:
            return None
        f = np.asarray(feet, dtype=float).reshape(4, 3)
        if not np.all(np.isfinite(f)):
            return None
        return f - self.hips

    def _update_slope(self, gs: Any, odom: Any, dt: float) -> None:
        """Virtual slope (§2.3.5): pitch of the line through the stance feet, level frame."""
        c = self.cfg
        feet = getattr(odom, "feet_body", None) if odom is not None else None
        if feet is None:
            return
        f = np.asarray(feet, dtype=float).reshape(4, 3)
        idx = [i for i in range(4) if gs.stance[i] and np.all(np.isfinite(f[i]))]
        if len(idx) < 2:
            return
        roll, pitch, _ = odom.rpy()
        cr, sr, cp, sp = math.cos(roll), math.sin(roll), math.cos(pitch), math.sin(pitch)
        R = np.array([[cp, sp * sr, sp * cr], [0.0, cr, -sr], [-sp, cp * sr, cp * cr]])
        lv = f[idx] @ R.T  # Ry(pitch) Rx(roll) p_body: yaw-free, gravity-aligned
        x, z = lv[:, 0], lv[:, 2]
        if np.ptp(x) < c.terrain_min_dx:
            return
        xm = x - x.mean()
        b = float(np.dot(xm, z - z.mean()) / np.dot(xm, xm))
        raw = -math.atan(b)  # rising ahead (b > 0) = nose-up = negative REP-103 pitch
        if not self._slope_valid or c.terrain_filter_time <= 0.0:
            self._slope = raw
        else:
            a = dt / (c.terrain_filter_time + dt)
            self._slope += a * (raw - self._slope)
        self._slope_valid = True

    def _torso_height(self, gs: Any, H_to: float, f: float) -> tuple[float, float]:
        """h_d, dh_d/dt over a half cycle (eq. 10 text: related to the z key points).

        Stance: cubic from (H_s, v_td of the previous half cycle) to (H_s + H_to, v_to) in
        t_stand (the leg goes from p_z0 = z_s to p_z1 = z_s - H_to); flight: ballistic from
        (H_s + H_to, v_to), which lands at (H_s, v_td) by eq. 1. Trot: constant H_s, except
        the first stance after a flight, which brings the rate from v_td back to 0."""
        if int(gs.gait) == 0 or f <= 0.0:
            self._v_start = self._v_end = 0.0
            self._half_pos = None
            return self.H_s, 0.0
        half = gs.cycle_phase % 0.5
        if self._half_pos is not None and half < self._half_pos - 0.25:  # new half cycle
            self._v_start = self._v_end
        self._half_pos = half
        self._v_end = float(gs.v_touchdown)
        rate = getattr(gs, "clock_rate", None)
        scale = 1.0 if rate is None else float(rate) / f
        tau = half / f
        if tau < gs.t_stand or gs.t_sky <= 0.0:
            h, hd = cubic_segment(self.H_s, self._v_start, self.H_s + H_to, gs.v_takeoff,
                                  gs.t_stand, tau)
        else:
            s = min(tau - gs.t_stand, gs.t_sky)
            h = self.H_s + H_to + gs.v_takeoff * s - 0.5 * self.g * s * s
            hd = gs.v_takeoff - self.g * s
        return float(h), float(hd) * scale

    def _placement_integral(self, gs: Any, odom_state: Any, v_meas: np.ndarray,
                            v_des: tuple[float, float], dt: float) -> np.ndarray:
        """Integral term of the foot placement (not in eq. 2): (k_xi, k_yi) times the
        integral of the torso's horizontal velocity error v - v_d, each axis limited to
        +-placement_integral_max [m], integrated only while the error is within
        +-placement_integral_band (a push is eq. 2's job); reset while standing and
        without an estimate.

        Eq. 2's proportional term leaves a static error wherever a steady placement offset
        is needed, e.g. a lateral command in a turn (docs/architecture.md §5, deviations
        row 8)."""
        c = self.cfg
        if odom_state is None or int(gs.gait) == 0:
            self._vint[:] = 0.0
            return np.zeros(2)
        for i in range(2):  # a push or a transient is eq. 2's job: no wind-up from it
            err = float(v_meas[i]) - v_des[i]
            if abs(err) <= c.placement_integral_band:
                self._vint[i] += dt * err
        out = np.zeros(2)
        for i, k in ((0, c.k_xi), (1, c.k_yi)):
            if k > 0.0:  # anti-windup: the integral stops where its offset is limited
                lim = c.placement_integral_max / k
                self._vint[i] = min(lim, max(-lim, self._vint[i]))
                out[i] = k * self._vint[i]
            else:
                self._vint[i] = 0.0
        return out

    # ------------------------------------------------------------------ step

    def step(self, gait_state: Any, odom_state: Any = None,
             cmd: Sequence[float] | None = None) -> LegPlan:
        """Targets for this tick. gait_state: GaitFsmOutput (or an object with its fields);
        odom_state: OdomState or None; cmd: (vx, vy, wz), default gait_state.cmd_vel (the
        FSM-limited command, which is what the planner should follow)."""
        c = self.cfg
        gs = gait_state
        t = float(gs.t)
        dt = 0.0 if self._prev_t is None else max(0.0, t - self._prev_t)
        vx_d, vy_d, wz_d = (float(v) for v in (cmd if cmd is not None else gs.cmd_vel))
        if odom_state is not None:
            v_meas = np.asarray(odom_state.lin_vel, dtype=float)[:2]
            wz = float(np.asarray(odom_state.ang_vel, dtype=float)[2])
            _, imu_pitch, _ = odom_state.rpy()
        else:
            v_meas, wz, imu_pitch = np.array([vx_d, vy_d]), wz_d, 0.0
        f = float(gs.step_frequency)
        H_p, H_to = heights_from_velocities(gs.v_takeoff, gs.v_touchdown, self.g)
        timing = Timing(gs.t_sky, gs.t_stand, gs.t_swing, gs.v_takeoff, gs.v_touchdown)
        T_r = gs.t_stand if c.raibert_time == "stance" else gs.t_swing
        feet = self._feet_leg(odom_state)
        p_int = self._placement_integral(gs, odom_state, v_meas, (vx_d, vy_d), dt)
        # Not in eq. 2: in a steady turn the ground must supply the centripetal force
        # m v_d x w_d, so the mean foot position lies (h / g) v_d x w_d from under the hip
        # (the inverted pendulum); without it eq. 2 gets that offset from a lateral
        # velocity error.
        if int(gs.gait) != 0:
            p_int = p_int + c.k_centripetal * (self.H_s / self.g) * np.array(
                [vy_d * wz_d, -vx_d * wz_d])
        self._update_slope(gs, odom_state, dt)
        h, hd = self._torso_height(gs, H_to, f)
        pitch_d = float(np.clip(c.k_terrain_pitch * self._slope, -c.terrain_pitch_max,
                                c.terrain_pitch_max))
        x_off = c.k_swing_pitch * abs(self.z_s) * math.sin(imu_pitch)
        rates = getattr(gs, "leg_phase_rate", None)

        pos = np.zeros((4, 3))
        vel = np.zeros((4, 3))
        place = np.zeros((4, 2))
        swing_flags = []
        for i in range(4):
            vh_d = hip_velocity((vx_d, vy_d), wz_d, self.hips[i, :2])
            vh = hip_velocity(v_meas, wz, self.hips[i, :2])
            p_r, v_td_xy = raibert_foot(vh_d, vh, T_r, (c.k_xv, c.k_yv))
            p_r += p_int
            tgt = self.neutral[i, :2] + np.clip(p_r, [-c.max_step_x, -c.max_step_y],
                                                [c.max_step_x, c.max_step_y])
            tgt[0] += x_off
            place[i] = tgt
            in_swing = (not gs.stance[i]) and int(gs.gait) != 0
            swing_flags.append(in_swing)
            phase = float(gs.leg_phase[i])
            if not in_swing:
                self._swing[i] = None
                pos[i] = feet[i] if feet is not None else self.neutral[i]
                vel[i] = (-vh_d[0], -vh_d[1], -hd)
                self._prev_phase[i] = phase
                continue
            sw = self._swing[i]
            if sw is None:  # lift-off: latch the key points and the start state
                kp = z_keypoints(timing, self.z_s, H_to, c.swing_height, c.lambda_0,
                                 c.lambda_1, c.lambda_2, c.lambda_3, self.g)
                lift = feet[i] if feet is not None else np.array(
                    [*(self.neutral[i, :2] - vh_d * 0.5 * T_r), kp.p[1]])
                sw = _Swing(kp=kp, T=kp.t_swing, lift_xy=lift[:2].copy(), z_lift=float(lift[2]),
                            y0=lift[:2].copy(), yd0=-vh, y1=tgt.copy(), yd1=v_td_xy)
                self._swing[i] = sw
                self._prev_phase[i] = phase
            # phase rate -> swing-time rate
            if rates is not None:
                prate = float(rates[i])
            elif dt > 0.0 and phase > self._prev_phase[i]:
                prate = (phase - self._prev_phase[i]) / dt
            else:
                prate = 1.0 / sw.T if phase < 1.0 else 0.0
            self._prev_phase[i] = phase
            tau = phase * sw.T
            scale = prate * sw.T
            # x, y: re-planned Hermite from the current planned state to the target
            y, yd = cubic_segment(sw.y0, sw.yd0, sw.y1, sw.yd1, sw.T - sw.tau0, tau - sw.tau0)
            if phase < c.placement_freeze_phase:
                sw.tau0, sw.y0, sw.yd0, sw.y1, sw.yd1 = tau, y, yd, tgt.copy(), v_td_xy
            # z: key points 1..4, from the measured lift-off height to key point 2
            z, zd = _swing_z_from(sw.kp, sw.z_lift, tau)
            pos[i] = (y[0], y[1], z)
            vel[i] = (yd[0] * scale, yd[1] * scale, zd * scale)
        self._prev_t = t
        return LegPlan(
            t=t, swing=tuple(swing_flags),  # type: ignore[arg-type]
            foot_position=pos, foot_velocity=vel, height=h, height_rate=hd, vx=vx_d,
            vy=vy_d, roll=0.0, pitch=pitch_d, yaw_rate=wz_d, terrain_pitch=self._slope,
            placement=place)


def _swing_z_from(kp: ZKeypoints, z_lift: float, t_in_swing: float) -> tuple[float, float]:
    """Like kp.swing_z, but starting at the measured lift-off height (§2.2.3: the start
    point comes from the feedback); with no withdrawal segment (trot) key point 2 moves too."""
    if abs(z_lift - kp.p[1]) < 1e-12:
        return kp.swing_z(t_in_swing)
    p2 = z_lift if kp.t[2] - kp.t[1] <= _EPS else kp.p[2]
    shifted = ZKeypoints(t=kp.t, p=(kp.p[0], z_lift, p2, kp.p[3], kp.p[4]), v=kp.v)
    return shifted.swing_z(t_in_swing)


def swing_z(kp: ZKeypoints, t_in_swing: float) -> tuple[float, float]:
    """(z, dz/dt) of the swing foot at t_in_swing from lift-off (see ZKeypoints.swing_z)."""
    return kp.swing_z(t_in_swing)


__all__ = [
    "LegPlan", "PlannerConfig", "PlannerCore", "ZKeypoints", "cubic_segment",
    "default_config_path", "hip_velocity", "load_planner_config", "raibert_foot", "swing_z",
    "z_keypoints",
]
