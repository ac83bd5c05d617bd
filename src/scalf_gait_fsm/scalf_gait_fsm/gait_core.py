"""Gait state machine core of SCalf-III (paper §2.2.1 eq. 1, §2.3.3, §2.3.4). No rclpy.

Frames REP-103 (z up), leg order RF, LF, RH, LH = 0..3, G1 = {LF, RH} = {1, 2},
G2 = {RF, LH} = {0, 3} (docs/conventions.md).

Gait clock: a continuous cycle counter Phi (cycles) advances at f (times the time
accelerator during a transition). G1 nominally touches down at integer Phi, G2 half a cycle
later; each stance lasts the duty d = t_stand * f cycles, each swing the rest. Contact
events move single legs off this schedule (early touch-down, early lift-off, §2.3.3).
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, fields
from enum import IntEnum
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_gait_fsm.fall_monitor import FallInput, FallLimits, FallMonitor

LEG_NAMES: tuple[str, ...] = ("rf", "lf", "rh", "lh")
G1: tuple[int, int] = (1, 2)  # {LF, RH}
G2: tuple[int, int] = (0, 3)  # {RF, LH}
# Nominal touch-down of each leg in cycles: G1 at integer Phi, G2 half a cycle later.
LEG_OFFSET: tuple[float, ...] = (0.5, 0.0, 0.0, 0.5)
_EPS = 1e-9
_PACKAGE = "scalf_gait_fsm"
_IGNORED_KEYS = frozenset({"use_sim_time"})  # node parameters that are not FSM config


class Gait(IntEnum):
    """Active gait (values match scalf_msgs/GaitState)."""

    STAND = 0
    TROT = 1
    FLYING_TROT = 2


class GaitRequest(IntEnum):
    """Requested gait; AUTO lets the FSM choose (values match scalf_msgs/GaitState)."""

    STAND = 0
    TROT = 1
    FLYING_TROT = 2
    AUTO = 3


_GAIT_TEXT = {Gait.STAND: "stand", Gait.TROT: "trot", Gait.FLYING_TROT: "flying trot"}


def _other_pair(leg: int) -> tuple[int, int]:
    return G2 if leg in G1 else G1


# --------------------------------------------------------------------------- eq. 1


@dataclass(frozen=True)
class Timing:
    """Flight timing of eq. 1. Times [s]; vertical torso velocities [m/s], z up."""

    t_sky: float    # flight (vacant) time, no foot on the ground
    t_stand: float  # stance time of one diagonal pair
    t_swing: float  # swing time of one diagonal pair, = 1/f - t_stand
    v_to: float     # torso vertical velocity at take-off, >= 0 (upward)
    v_td: float     # torso vertical velocity at touch-down, <= 0 (downward)


def flight_timing(f: float, H_p: float, H_to: float, g: float = 9.81) -> Timing:
    """Eq. 1 with signs derived in REP-103 (z up), g > 0 the magnitude of gravity.

    Heights are torso heights above its touch-down height (appendix A1-A2): the torso leaves
    the ground at H_to, rises ballistically to the peak H_p and falls H_p to touch-down.
    Rise t_1 = sqrt(2 (H_p - H_to) / g), fall t_2 = sqrt(2 H_p / g), t_sky = t_1 + t_2;
    v_to = +sqrt(2 g (H_p - H_to)) (upward), v_td = v_to - g t_sky = -sqrt(2 g H_p)
    (downward). t_stand = 1/(2f) - t_sky, t_swing = 1/(2f) + t_sky. The paper's eq. 1 uses
    g = -9.8 and prints v_to with the wrong sign for z up; this form is the physical one.
    Trot: H_p = H_to = 0 gives t_sky = 0, t_stand = t_swing = 1/(2f).

    Raises ValueError if an input is out of range or the flight does not fit in the cycle.
    """
    for name, v in (("f", f), ("H_p", H_p), ("H_to", H_to), ("g", g)):
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
            raise ValueError(f"flight_timing: {name} must be a finite number, got {v!r}")
    if f <= 0.0:
        raise ValueError(f"flight_timing: step frequency f must be > 0 Hz, got {f}")
    if g <= 0.0:
        raise ValueError(f"flight_timing: g is the magnitude of gravity and must be > 0, "
                         f"got {g}")
    if H_to < 0.0:
        raise ValueError(f"flight_timing: take-off height H_to must be >= 0 m, got {H_to}")
    if H_p < H_to:
        raise ValueError(f"flight_timing: peak height H_p = {H_p} m must be >= take-off "
                         f"height H_to = {H_to} m (Table 1)")
    rise = math.sqrt(2.0 * (H_p - H_to) / g)
    fall = math.sqrt(2.0 * H_p / g)
    t_sky = rise + fall
    half = 0.5 / f
    t_stand = half - t_sky
    if t_stand <= 0.0:
        raise ValueError(f"flight_timing: the flight does not fit in the cycle: t_sky = "
                         f"{t_sky:.4f} s >= 1/(2f) = {half:.4f} s (f = {f} Hz, H_p = {H_p} "
                         f"m, H_to = {H_to} m); lower H_p or f")
    return Timing(t_sky=t_sky, t_stand=t_stand, t_swing=half + t_sky,
                  v_to=g * rise, v_td=0.0 - g * fall)


def heights_from_velocities(v_to: float, v_td: float, g: float = 9.81) -> tuple[float, float]:
    """Inverse of eq. 1 for the heights: (H_p, H_to) from v_to >= 0 and v_td <= 0."""
    H_p = v_td * v_td / (2.0 * g)
    return H_p, max(0.0, H_p - v_to * v_to / (2.0 * g))


# --------------------------------------------------------------------------- inputs


def quat_to_rpy(q_wxyz: Sequence[float]) -> tuple[float, float, float]:
    """(roll, pitch, yaw) [rad], ZYX intrinsic (REP-103), from a (w, x, y, z) quaternion."""
    w, x, y, z = (float(v) for v in q_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if n <= 0.0 or not math.isfinite(n):
        raise ValueError(f"quat_to_rpy: invalid quaternion {q_wxyz!r}")
    w, x, y, z = w / n, x / n, y / n, z / n
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def rpy_to_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(w, x, y, z) quaternion of ZYX intrinsic roll, pitch, yaw [rad]."""
    cr, sr = math.cos(roll / 2), math.sin(roll / 2)
    cp, sp = math.cos(pitch / 2), math.sin(pitch / 2)
    cy, sy = math.cos(yaw / 2), math.sin(yaw / 2)
    return (cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy)


@dataclass
class OdomState:
    """Torso state estimate (from /odom) plus optional sensing the cores use.

    lin_vel / ang_vel are in base_link (nav_msgs/Odometry twist, REP-105);
    orientation is (w, x, y, z) of base_link in odom. terrain_inclination is the terrain
    inclination under the feet and ahead (the downward range sensor, §2.3.4 (b);
    `scalf_gait_fsm.terrain_ahead`) [rad, >= 0] (None: not measured);
    terrain_ahead_known is False when the range sensor gave no valid reading, so the
    inclination is the one under the feet only.
    feet_body is the (4, 3) foot positions in base_link from forward kinematics (None: not
    known); the planner uses it for the virtual slope and the lift-off positions.
    height_above_ground is the estimator's torso height over the ground under it [m] (None:
    not known); the fall monitor uses it.
    """

    position: Sequence[float] = (0.0, 0.0, 0.0)
    orientation: Sequence[float] = (1.0, 0.0, 0.0, 0.0)
    lin_vel: Sequence[float] = (0.0, 0.0, 0.0)
    ang_vel: Sequence[float] = (0.0, 0.0, 0.0)
    terrain_inclination: float | None = None
    feet_body: Any = None
    terrain_ahead_known: bool = True
    height_above_ground: float | None = None

    def rpy(self) -> tuple[float, float, float]:
        """(roll, pitch, yaw) [rad]."""
        return quat_to_rpy(self.orientation)

    def is_finite(self) -> bool:
        """All required numbers are finite (the optional ones may be None)."""
        vals = [*self.position, *self.orientation, *self.lin_vel, *self.ang_vel]
        if self.terrain_inclination is not None:
            vals.append(self.terrain_inclination)
        return all(math.isfinite(float(v)) for v in vals)


# --------------------------------------------------------------------------- config


@dataclass
class GaitFsmConfig:
    """Every parameter of the gait FSM (config/gait_fsm.yaml has the same names)."""

    gravity: float = 9.81                    # |g| [m/s^2]
    # eq. 1 per gait. Trot uses H_p = H_to = 0 (§2.3.4).
    trot_step_frequency: float = 1.5         # f [Hz], §3.3
    flying_trot_step_frequency: float = 1.5  # f [Hz]
    flying_trot_peak_height: float = 0.02    # H_p [m], Table 1: >= H_to
    flying_trot_takeoff_height: float = 0.01  # H_to [m], Table 1: >= 0
    # cmd_vel limits per gait [m/s, rad/s]; in stand the command is 0.
    trot_vx_max: float = 2.6
    trot_vx_min: float = -0.8
    trot_vy_max: float = 0.3
    trot_wz_max: float = 0.5
    flying_trot_vx_max: float = 4.0
    flying_trot_vx_min: float = -0.5
    flying_trot_vy_max: float = 0.3
    flying_trot_wz_max: float = 0.5
    accel_vx: float = 1.0                    # [m/s^2]
    accel_vy: float = 0.5                    # [m/s^2]
    accel_wz: float = 1.0                    # [rad/s^2]
    # contact merging (§2.3.3)
    early_touchdown_phase: float = 0.6       # swing phase from which contact = touch-down
    early_liftoff_debounce: float = 0.03     # [s] contact loss in stance before lift-off
    late_touchdown_wait: float = 0.0         # [s] swing waits for contact past the timer
    gain_ramp_time_touchdown: float = 0.05   # [s] swing -> stance gains
    gain_ramp_time_liftoff: float = 0.05     # [s] stance -> swing gains
    # start / stop
    stop_speed: float = 0.05                 # [m/s, rad/s] command below which we may stop
    # gait transition (§2.3.4)
    transition_speed: float = 1.5            # [m/s] |(vx, vy)| reduced to this first
    transition_settle_time: float = 0.2      # [s] held at the reduced speed
    time_accelerator: float = 1.5            # clock factor until the pair-switch boundary
    theta_limp: float = 0.034                # theta_limp [rad], pitch, §3.3
    theta_limr: float = 0.026                # theta_limr [rad], roll, §3.3
    v_lim: float = 0.1                       # v_lim [m/s], §3.3
    psi_limp: float = 0.15                   # psi_limp [rad], terrain inclination, §3.3
    steady_window: float = 2.0               # [s] window of the steady-trot conditions
    attitude_abs_limit: float = 0.2          # [rad] |roll|, |pitch| backstop for flying trot
    safety_debounce: float = 0.02            # [s] flying trot -> trot condition held
    terrain_sensor_required: bool = False    # no range reading blocks flying trot
    terrain_exit_immediate: bool = True      # terrain switch-down skips the speed reduction
    safety_in_manual: bool = True            # safety drops a manual flying trot too
    # auto mode
    auto_up_speed: float = 1.8               # [m/s] trot -> flying trot above
    auto_down_speed: float = 1.4             # [m/s] flying trot -> trot below
    auto_stand_speed: float = 0.02           # [m/s, rad/s] at or below: stand
    auto_stand_delay: float = 1.0            # [s] command at stand speed before stopping
    initial_request: str = "stand"           # stand | trot | flying_trot | auto
    # fall detection (scalf_gait_fsm.fall_monitor): latched until reset_fall()
    fall_max_tilt: float = 0.9               # [rad] |roll| or |pitch| above: fallen
    fall_min_height: float = 0.45            # [m] height above ground below: fallen
    fall_unloaded_time: float = 0.5          # [s] no foot in contact longer: fallen
    fall_max_speed: float = 10.0             # [m/s] estimated speed above: diverged
    fall_confirm_time: float = 0.1           # [s] tilt, height, divergence held this long
    fall_reset_grace: float = 2.0            # [s] after a reset: height, unloaded not judged

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> GaitFsmConfig:
        """From a flat mapping or a parameter file mapping (/**: ros__parameters:).

        Unknown keys raise ValueError (typos must not pass silently)."""
        if "/**" in m:
            m = m["/**"]
        if "ros__parameters" in m:
            m = m["ros__parameters"]
        from scalf_gait_fsm.terrain_ahead import TerrainAheadConfig  # same file, own keys

        ignored = _IGNORED_KEYS | {f.name for f in fields(TerrainAheadConfig)}
        m = {k: v for k, v in m.items() if k not in ignored}
        names = {f.name: f for f in fields(cls)}
        unknown = sorted(set(m) - set(names))
        if unknown:
            raise ValueError(f"GaitFsmConfig: unknown parameters {unknown}")
        kw: dict[str, Any] = {}
        for k, v in m.items():
            default = getattr(cls, k)
            if isinstance(default, bool):
                if not isinstance(v, bool):
                    raise ValueError(f"GaitFsmConfig: {k} must be a bool, got {v!r}")
            elif isinstance(default, str):
                if not isinstance(v, str):
                    raise ValueError(f"GaitFsmConfig: {k} must be a string, got {v!r}")
            else:
                if isinstance(v, bool) or not isinstance(v, (int, float)):
                    raise ValueError(f"GaitFsmConfig: {k} must be a number, got {v!r}")
                v = float(v)
            kw[k] = v
        cfg = cls(**kw)
        cfg.validate()
        return cfg

    def validate(self) -> None:
        """Raise ValueError on inconsistent values (checks eq. 1 for both gaits)."""
        for f in fields(self):
            v = getattr(self, f.name)
            if isinstance(v, float) and (not math.isfinite(v)):
                raise ValueError(f"GaitFsmConfig: {f.name} must be finite, got {v}")
        for name in ("accel_vx", "accel_vy", "accel_wz", "trot_step_frequency",
                     "flying_trot_step_frequency", "time_accelerator", "steady_window"):
            if getattr(self, name) <= 0.0:
                raise ValueError(f"GaitFsmConfig: {name} must be > 0")
        for name in ("early_liftoff_debounce", "late_touchdown_wait",
                     "gain_ramp_time_touchdown", "gain_ramp_time_liftoff", "stop_speed",
                     "transition_speed", "transition_settle_time", "theta_limp",
                     "theta_limr", "v_lim", "psi_limp", "safety_debounce", "auto_stand_speed",
                     "attitude_abs_limit",
                     "auto_stand_delay"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"GaitFsmConfig: {name} must be >= 0")
        if self.time_accelerator < 1.0:
            raise ValueError("GaitFsmConfig: time_accelerator must be >= 1 (1 = off)")
        if not 0.0 < self.early_touchdown_phase <= 1.0:
            raise ValueError("GaitFsmConfig: early_touchdown_phase must be in (0, 1]")
        if not self.auto_down_speed < self.auto_up_speed:
            raise ValueError("GaitFsmConfig: auto_down_speed must be < auto_up_speed "
                             "(hysteresis)")
        if self.auto_up_speed > self.flying_trot_vx_max:
            raise ValueError("GaitFsmConfig: auto_up_speed must be <= flying_trot_vx_max")
        for g in ("trot", "flying_trot"):
            if not (getattr(self, f"{g}_vx_min") <= 0.0 <= getattr(self, f"{g}_vx_max")):
                raise ValueError(f"GaitFsmConfig: need {g}_vx_min <= 0 <= {g}_vx_max")
            for a in ("vy_max", "wz_max"):
                if getattr(self, f"{g}_{a}") < 0.0:
                    raise ValueError(f"GaitFsmConfig: {g}_{a} must be >= 0")
        _parse_request(self.initial_request)
        try:
            self.fall_limits().validate()
        except ValueError as exc:
            raise ValueError(f"GaitFsmConfig: {exc}") from None
        for gait in (Gait.TROT, Gait.FLYING_TROT):
            tm = self.timing(gait)  # raises ValueError with the reason
            if self.late_touchdown_wait >= tm.t_stand:
                raise ValueError("GaitFsmConfig: late_touchdown_wait must be < t_stand")

    def frequency(self, gait: Gait) -> float:
        """Step frequency f [Hz] of a gait (stand: the trot frequency)."""
        if gait == Gait.FLYING_TROT:
            return self.flying_trot_step_frequency
        return self.trot_step_frequency

    def heights(self, gait: Gait) -> tuple[float, float]:
        """(H_p, H_to) [m] of a gait; 0 for trot and stand."""
        if gait == Gait.FLYING_TROT:
            return self.flying_trot_peak_height, self.flying_trot_takeoff_height
        return 0.0, 0.0

    def timing(self, gait: Gait) -> Timing:
        """Eq. 1 timing of a gait (stand: the trot timing)."""
        H_p, H_to = self.heights(gait)
        return flight_timing(self.frequency(gait), H_p, H_to, self.gravity)

    def fall_limits(self) -> FallLimits:
        """The fall monitor's thresholds."""
        return FallLimits(self.fall_max_tilt, self.fall_min_height, self.fall_unloaded_time,
                          self.fall_max_speed, self.fall_confirm_time, self.fall_reset_grace)

    def limits(self, gait: Gait) -> tuple[float, float, float, float]:
        """(vx_min, vx_max, vy_max, wz_max) of a gait; all 0 in stand."""
        if gait == Gait.STAND:
            return 0.0, 0.0, 0.0, 0.0
        p = "trot" if gait == Gait.TROT else "flying_trot"
        return (getattr(self, f"{p}_vx_min"), getattr(self, f"{p}_vx_max"),
                getattr(self, f"{p}_vy_max"), getattr(self, f"{p}_wz_max"))


def default_config_path() -> Path:
    """share/scalf_gait_fsm/config/gait_fsm.yaml if installed, else the source tree's."""
    from scalf_description.params import package_config

    return package_config(_PACKAGE, "gait_fsm.yaml", __file__)


def read_config_file(path: str | Path | None = None) -> Mapping[str, Any]:
    """The mapping of a gait_fsm.yaml (default: default_config_path())."""
    import yaml

    p = Path(path) if path is not None else default_config_path()
    with p.open("r", encoding="utf-8") as fh:
        data = yaml.safe_load(fh)
    if not isinstance(data, Mapping):
        raise ValueError(f"{p}: expected a mapping '/**: ros__parameters:'")
    return data


def load_gait_fsm_config(path: str | Path | None = None) -> GaitFsmConfig:
    """Read a gait_fsm.yaml (/**: ros__parameters:) into a validated GaitFsmConfig."""
    return GaitFsmConfig.from_mapping(read_config_file(path))


def _parse_request(r: Any) -> GaitRequest:
    if isinstance(r, GaitRequest):
        return r
    if isinstance(r, str):
        key = r.strip().upper().replace(" ", "_").replace("-", "_")
        if key in GaitRequest.__members__:
            return GaitRequest[key]
        raise ValueError(f"unknown gait request {r!r}")
    if isinstance(r, (int,)) and not isinstance(r, bool):
        return GaitRequest(int(r))  # ValueError if out of range
    raise ValueError(f"unknown gait request {r!r}")


# --------------------------------------------------------------------------- output


@dataclass(frozen=True)
class GaitState:
    """Output of GaitFsm.step. Per-leg tuples are in the order RF, LF, RH, LH.

    The fields up to cmd_vel are those of scalf_msgs/GaitState, in its order (t is the
    header stamp); the ones after it have defaults, so a GaitState can be rebuilt from the
    message alone (the planner then estimates the phase rates itself)."""

    t: float                                   # time of this state [s]
    gait: Gait                                 # active gait
    requested: GaitRequest                     # last valid request (may be AUTO)
    step_frequency: float                      # f of the active gait [Hz]
    t_stand: float                             # eq. 1 [s]
    t_swing: float                             # eq. 1 [s]
    t_sky: float                               # eq. 1 [s]
    v_takeoff: float                           # eq. 1, v_to >= 0 [m/s]
    v_touchdown: float                         # eq. 1, v_td <= 0 [m/s]
    cycle_phase: float                         # [0, 1), G1 nominal touch-down at 0
    stance: tuple[bool, bool, bool, bool]      # leg in stance
    leg_phase: tuple[float, float, float, float]   # in the current stance / swing [0, 1]
    gain_ramp: tuple[float, float, float, float]   # 0 swing gains .. 1 stance gains
    transition_in_progress: bool
    transition_reason: str                     # last transition, or refusal; last transition
    cmd_vel: tuple[float, float, float]        # (vx, vy, wz) after limiting [m/s, rad/s]
    clock_rate: float | None = None            # d(cycle phase)/dt incl. accelerator [1/s]
    leg_phase_rate: tuple[float, float, float, float] | None = None  # [1/s], 0 if held
    transition_target: Gait | None = None      # gait being switched to (= gait if none)
    events: tuple[str, ...] = ()               # leg and gait events of this step
    warnings: tuple[str, ...] = ()             # new warnings of this step (once per kind)
    fallen: bool = False                       # a fall is latched (the gait is STAND)
    fall_reason: str = ""                      # what detected it ("" when not fallen)

    @property
    def flight(self) -> bool:
        """No leg in stance (the flying-trot vacant phase)."""
        return not any(self.stance)


# --------------------------------------------------------------------------- FSM


@dataclass
class _Leg:
    stance: bool = True
    seg_start: float = 0.0    # Phi where the current stance / swing began
    td_nominal: float = 0.0   # nominal touch-down of this stance, or ending this swing
    held: bool = False        # past the timer boundary, waiting (contact / other pair)
    had_contact: bool = False
    no_contact_time: float = 0.0
    gain: float = 1.0


@dataclass
class _Transition:
    kind: str          # "stop" or "gait"
    source: Gait
    target: Gait
    reason: str
    stage: str = "slowing"   # gait: slowing -> accelerating; stop: slowing -> waiting
    settle: float = 0.0


@dataclass
class _Sample:
    t: float
    roll: float
    pitch: float
    vx: float
    vy: float
    sum_roll: float = 0.0   # running totals of roll and pitch up to and including this
    sum_pitch: float = 0.0  # sample [rad], for O(1) window means


def _fluct(vals: Sequence[float]) -> float:
    """Largest deviation from the window mean."""
    m = sum(vals) / len(vals)
    return max(abs(v - m) for v in vals)


def _cycle_average(vals: Sequence[float], n: int) -> Sequence[float]:
    """Trailing moving average over n samples (one gait cycle): removes the stride-periodic
    oscillation a steady gait always has, keeps drifts and disturbances. Fewer than n
    samples: the values themselves."""
    if n <= 1 or len(vals) <= n:
        return vals
    c = np.cumsum(np.asarray(vals, dtype=float))
    return (c[n - 1:] - np.concatenate(([0.0], c[:-n]))) / n


class GaitFsm:
    """Time state machine from the step frequency merged with contact events (§2.3.3),
    cmd_vel limiting and trot <-> flying-trot transitions (§2.3.4).

    Call step() once per control tick with the latest inputs."""

    def __init__(self, config: GaitFsmConfig | Mapping[str, Any] | None = None) -> None:
        if config is None:
            config = GaitFsmConfig()
        elif not isinstance(config, GaitFsmConfig):
            config = GaitFsmConfig.from_mapping(config)
        config.validate()
        self.cfg = config
        self._gait = Gait.STAND
        self._timing = config.timing(Gait.TROT)
        self._f = config.frequency(Gait.TROT)
        self._phi = 0.0
        self._legs = [_Leg() for _ in range(4)]
        self._request = _parse_request(config.initial_request)
        self._cmd_raw = (0.0, 0.0, 0.0)
        self._cmd_out = [0.0, 0.0, 0.0]
        self._contacts = (True, True, True, True)
        self._trans: _Transition | None = None
        self._reason = "initial: stand"
        self._refusal = ""
        self._warned: set[str] = set()
        self._samples: deque[_Sample] = deque()
        self._monitor_start: float | None = None
        self._gait_since: float | None = None  # time the active gait began
        self._switched = False                 # gait changed this step (stamp _gait_since)
        self._unsafe_since: float | None = None
        self._slow_since: float | None = None
        self._last_t: float | None = None
        self._odom: OdomState | None = None
        self._fall = FallMonitor(config.fall_limits())

    # ------------------------------------------------------------------ public

    @property
    def gait(self) -> Gait:
        """Active gait."""
        return self._gait

    @property
    def fallen(self) -> bool:
        """A fall is latched: the FSM stands and ignores gait requests until reset_fall()."""
        return self._fall.latched

    def reset_fall(self) -> str:
        """The operator's explicit reset of a latched fall; the gait stays STAND until the
        next request. Returns what it did, in one line."""
        if not self._fall.latched:
            return "no fall latched: nothing to reset"
        why = self._fall.reason
        self._fall.reset()
        self._reason = f"fall reset by the operator (was: {why}): standing until a request"
        return self._reason

    def step(self, t: float, dt: float, contacts4: Sequence[bool] | None,
             request: GaitRequest | int | str | None, cmd_vel3: Sequence[float] | None,
             odom_state: OdomState | None) -> GaitState:
        """Advance by dt [s] to time t [s] and return the gait state.

        contacts4: per-leg contact flags (None keeps the last); request: gait request
        (None keeps the last); cmd_vel3: (vx, vy, wz) in base_link (None keeps the last;
        NaN / inf rejected); odom_state: torso estimate (None: unknown)."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"GaitFsm.step: dt must be finite and >= 0, got {dt}")
        if not math.isfinite(t):
            raise ValueError(f"GaitFsm.step: t must be finite, got {t}")
        warnings: list[str] = []
        events: list[str] = []
        if self._fall.latched and request is not None:
            self._warn("fallen_request", f"gait request {request!r} ignored: a fall is "
                       "latched, reset it first (reported once)", warnings)
            request = None
        self._read_inputs(contacts4, request, cmd_vel3, odom_state, warnings)
        fell = self._fall.update(t, _fall_input(odom_state, self._contacts))
        if fell:
            self._on_fall(fell, events)
        self._monitor(t)
        desired, why = self._desired_gait(t)
        self._plan_transition(desired, why, events)
        self._limit_cmd(dt)
        self._progress_transition(dt, events)
        self._update_contact_timers(dt)
        if self._gait != Gait.STAND:
            self._advance(dt, events)
        self._check_stopped(events)
        self._ramp_gains(dt)
        if self._switched or self._gait_since is None:
            self._gait_since = t
            self._switched = False
        self._last_t = t
        return self._state(t, events, warnings)

    # ------------------------------------------------------------------ inputs

    def _warn(self, kind: str, text: str, warnings: list[str]) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            warnings.append(text)

    def _read_inputs(self, contacts4: Sequence[bool] | None, request: Any,
                     cmd_vel3: Sequence[float] | None, odom: OdomState | None,
                     warnings: list[str]) -> None:
        if contacts4 is not None:
            try:
                c = tuple(bool(x) for x in contacts4)
            except TypeError:
                c = ()
            if len(c) == 4:
                self._contacts = c  # type: ignore[assignment]
            else:
                self._warn("contacts", f"contacts must have 4 entries, got {contacts4!r}: "
                           "keeping the last contacts (reported once)", warnings)
        if request is not None:
            try:
                self._request = _parse_request(request)
            except ValueError:
                self._warn("request", f"invalid gait request {request!r}: keeping "
                           f"{self._request.name} (reported once)", warnings)
        if cmd_vel3 is not None:
            try:
                v = tuple(float(x) for x in cmd_vel3)
            except (TypeError, ValueError):
                v = ()
            if len(v) != 3:
                self._warn("cmd_vel_shape", f"cmd_vel must be (vx, vy, wz), got {cmd_vel3!r}:"
                           " keeping the last valid command (reported once)", warnings)
            elif any(math.isnan(x) for x in v):
                self._warn("cmd_vel_nan", "cmd_vel contains NaN: rejected, keeping the last "
                           "valid command (reported once)", warnings)
            elif any(math.isinf(x) for x in v):
                self._warn("cmd_vel_inf", "cmd_vel contains inf: rejected, keeping the last "
                           "valid command (reported once)", warnings)
            else:
                self._cmd_raw = v  # type: ignore[assignment]
        if odom is not None:
            try:
                ok = odom.is_finite()
            except (TypeError, ValueError):
                ok = False
            if ok:
                self._odom = odom
            else:
                self._odom = None
                self._warn("odom", "odom_state has non-finite values: treated as no odometry"
                           " (reported once)", warnings)
        else:
            self._odom = None

    def _on_fall(self, why: str, events: list[str]) -> None:
        """A fall latched: stand at once (no transition), with the request reset to STAND."""
        self._gait = Gait.STAND
        self._trans = None
        self._request = GaitRequest.STAND
        for leg in self._legs:
            leg.stance, leg.held = True, False
        self._reset_monitor()
        self._reason = f"fall: {why}"
        events.append(self._reason)

    def _monitor(self, t: float) -> None:
        """Sliding window of attitude and velocity for the steady-trot test."""
        if self._odom is None:
            self._samples.clear()
            self._monitor_start = None
            return
        roll, pitch, _ = self._odom.rpy()
        v = self._odom.lin_vel
        if self._monitor_start is None:
            self._monitor_start = t
        s = self._samples
        if s:
            sr, sp = s[-1].sum_roll + roll, s[-1].sum_pitch + pitch
        else:
            sr, sp = roll, pitch
        s.append(_Sample(t, roll, pitch, float(v[0]), float(v[1]), sr, sp))
        while self._samples and self._samples[0].t < t - self.cfg.steady_window - _EPS:
            self._samples.popleft()

    def _reset_monitor(self) -> None:
        """The gait changed: the steady-trot time restarts (the attitude window goes on, it
        is the baseline for the switch-down deviation test)."""
        self._switched = True

    # ------------------------------------------------------------------ decisions

    def _speed(self) -> float:
        return math.hypot(self._cmd_raw[0], self._cmd_raw[1])

    def _unsafe_reason(self) -> str:
        """Why flying trot is unsafe now, '' if it is not (§2.3.4 switch-down conditions):
        terrain inclination > psi_limp, attitude off its window mean by more than
        theta_limp / theta_limr, |attitude| > attitude_abs_limit, or no odometry."""
        c = self.cfg
        o = self._odom
        if o is None:
            return "no odometry"
        roll, pitch, _ = o.rpy()
        terrain = self._terrain_reason()
        if terrain:
            return terrain
        if max(abs(pitch), abs(roll)) > c.attitude_abs_limit:
            return (f"|roll|, |pitch| {max(abs(pitch), abs(roll)):.3f} > attitude_abs_limit "
                    f"{c.attitude_abs_limit:.3f} rad")
        s = self._samples
        n = self._cycle_samples()
        if len(s) > n >= 1:
            # Attitude averaged over the last gait cycle, against the mean of the window
            # before it: a disturbance (a steady slope is not, and the stride's own
            # oscillation averages out).
            # Sums from the running totals: O(1) per tick instead of O(window).
            first, split, end = s[0], s[-n - 1], s[-1]
            nb = len(s) - n
            dp = abs((end.sum_pitch - split.sum_pitch) / n
                     - (split.sum_pitch - first.sum_pitch + first.pitch) / nb)
            if dp > c.theta_limp:
                return f"pitch deviation {dp:.3f} > theta_limp {c.theta_limp:.3f} rad"
            dr = abs((end.sum_roll - split.sum_roll) / n
                     - (split.sum_roll - first.sum_roll + first.roll) / nb)
            if dr > c.theta_limr:
                return f"roll deviation {dr:.3f} > theta_limr {c.theta_limr:.3f} rad"
        return ""

    def _terrain_reason(self) -> str:
        """The terrain condition of §2.3.4 (switch-down (a), switch-up (b)): why the terrain
        (under the feet and ahead) does not suit flying trot, '' if it does."""
        c = self.cfg
        o = self._odom
        if o is None:
            return ""
        if self._terrain_steep():
            return (f"terrain inclination {abs(o.terrain_inclination):.3f} > psi_limp "
                    f"{c.psi_limp:.3f} rad")
        if c.terrain_sensor_required and (o.terrain_inclination is None
                                          or not o.terrain_ahead_known):
            return "no terrain inclination measurement ahead"
        return ""

    def _terrain_steep(self) -> bool:
        """The terrain inclination is above psi_limp."""
        o = self._odom
        return (o is not None and o.terrain_inclination is not None
                and abs(o.terrain_inclination) > self.cfg.psi_limp)

    def _cycle_samples(self) -> int:
        """Number of attitude samples in one gait cycle of the current gait."""
        s = self._samples
        if len(s) < 2 or self._f <= 0.0:
            return 1
        dt = (s[-1].t - s[0].t) / (len(s) - 1)
        return max(1, int(round(1.0 / (self._f * dt)))) if dt > 0.0 else 1

    def _steady_reason(self, t: float) -> str:
        """Why trot is not steady enough to switch up (§2.3.4 a-c), '' if it is."""
        c = self.cfg
        unsafe = self._unsafe_reason()
        if unsafe:
            return unsafe
        win = c.steady_window - _EPS
        if (self._monitor_start is None or t - self._monitor_start < win
                or self._gait_since is None or t - self._gait_since < win):
            return f"trot not yet steady for the {c.steady_window:.2f} s window"
        s = self._samples
        n = self._cycle_samples()
        fp = _fluct(_cycle_average([x.pitch for x in s], n))
        if fp > c.theta_limp:
            return f"pitch fluctuation {fp:.3f} > theta_limp {c.theta_limp:.3f} rad"
        fr = _fluct(_cycle_average([x.roll for x in s], n))
        if fr > c.theta_limr:
            return f"roll fluctuation {fr:.3f} > theta_limr {c.theta_limr:.3f} rad"
        fv = max(_fluct(_cycle_average([x.vx for x in s], n)),
                 _fluct(_cycle_average([x.vy for x in s], n)))
        if fv > c.v_lim:
            return f"velocity fluctuation {fv:.3f} > v_lim {c.v_lim:.3f} m/s"
        return ""

    def _desired_gait(self, t: float) -> tuple[Gait, str]:
        """Gait wanted now from the request, auto mode and the safety conditions."""
        c = self.cfg
        req = self._request
        g = self._trans.target if self._trans is not None else self._gait
        self._refusal = ""
        auto = req == GaitRequest.AUTO
        if auto:
            speed = self._speed()
            moving = max(speed, abs(self._cmd_raw[2])) > c.auto_stand_speed
            if moving:
                self._slow_since = None
            elif self._slow_since is None:
                self._slow_since = t
            if g == Gait.STAND:
                want = Gait.TROT if moving else Gait.STAND
                why = "auto: command above auto_stand_speed" if moving else ""
            elif g == Gait.TROT:
                if speed > c.auto_up_speed:
                    want, why = Gait.FLYING_TROT, (f"auto: speed {speed:.2f} > auto_up_speed "
                                                   f"{c.auto_up_speed:.2f} m/s")
                elif (not moving and self._slow_since is not None
                      and t - self._slow_since >= c.auto_stand_delay - _EPS):
                    want, why = Gait.STAND, "auto: command at rest"
                else:
                    want, why = Gait.TROT, ""
            else:
                if speed < c.auto_down_speed:
                    want, why = Gait.TROT, (f"auto: speed {speed:.2f} < auto_down_speed "
                                            f"{c.auto_down_speed:.2f} m/s")
                else:
                    want, why = Gait.FLYING_TROT, ""
        else:
            want = Gait(int(req))
            why = f"request {_GAIT_TEXT[want]}"
        if want != Gait.FLYING_TROT:
            self._unsafe_since = None
            return want, why
        # flying trot wanted: safety and steadiness
        if self._gait == Gait.STAND:
            return Gait.TROT, "flying trot requested from stand: trot first"
        if self._gait == Gait.FLYING_TROT and self._trans is None:
            unsafe = self._unsafe_reason()
            if unsafe and (auto or c.safety_in_manual):
                if self._unsafe_since is None:
                    self._unsafe_since = t
                if t - self._unsafe_since >= c.safety_debounce - _EPS:
                    return Gait.TROT, f"safety: {unsafe}"
            else:
                self._unsafe_since = None
            return Gait.FLYING_TROT, why
        self._unsafe_since = None
        if self._trans is not None and self._trans.target == Gait.FLYING_TROT:
            unsafe = self._unsafe_reason()  # keep going unless it became unsafe
            if unsafe:
                return Gait.TROT, f"safety: {unsafe}"
            return Gait.FLYING_TROT, why
        steady = self._steady_reason(t)
        if steady:
            self._refusal = f"flying trot refused: {steady}"
            return Gait.TROT, self._refusal
        return Gait.FLYING_TROT, why + ", steady trot"

    def _plan_transition(self, desired: Gait, why: str, events: list[str]) -> None:
        """Start, cancel or keep transitions towards the desired gait."""
        tr = self._trans
        if tr is not None:
            if tr.target == desired:
                return
            if tr.kind == "stop" or tr.target == Gait.FLYING_TROT:
                self._reason = (f"cancelled {_GAIT_TEXT[tr.source]} -> "
                                f"{_GAIT_TEXT[tr.target]}: {why}")
                events.append(self._reason)
                self._trans = None
                tr = None
            else:
                return  # flying trot -> trot always completes
        cur = self._gait
        if desired == cur:
            return
        if cur == Gait.STAND:
            self._start_trot(why, events)
            return
        if desired == Gait.STAND:
            if cur == Gait.FLYING_TROT:
                self._begin(Gait.TROT, f"stand requested: flying trot -> trot first ({why})",
                            events)
            else:
                self._trans = _Transition("stop", cur, Gait.STAND, f"trot -> stand: {why}")
                self._reason = self._trans.reason
                events.append(self._reason)
            return
        self._begin(desired, why, events)

    def _begin(self, target: Gait, why: str, events: list[str]) -> None:
        try:
            self.cfg.timing(target)  # the new gait's timing is computed first
        except ValueError as e:
            self._refusal = f"{_GAIT_TEXT[target]} refused: {e}"
            return
        self._trans = _Transition("gait", self._gait, target,
                                  f"{_GAIT_TEXT[self._gait]} -> {_GAIT_TEXT[target]}: {why}")
        self._reason = self._trans.reason
        events.append(self._reason)

    def _start_trot(self, why: str, events: list[str]) -> None:
        """Stand -> trot: G1 lifts at its nominal lift-off boundary, G2 starts its stance."""
        self._timing = self.cfg.timing(Gait.TROT)
        self._f = self.cfg.frequency(Gait.TROT)
        d = self._duty()
        base = math.floor(self._phi) + 1.0
        self._phi = base + d
        for i, leg in enumerate(self._legs):
            leg.stance, leg.held = True, False
            leg.had_contact = self._contacts[i]
            leg.no_contact_time = 0.0
            if LEG_OFFSET[i] == 0.0:
                leg.td_nominal, leg.seg_start = base, base
            else:
                leg.td_nominal, leg.seg_start = base + 0.5, self._phi
        self._gait = Gait.TROT
        self._reset_monitor()
        self._reason = f"stand -> trot: {why}"
        events.append(self._reason)

    # ------------------------------------------------------------------ command

    def _limit_cmd(self, dt: float) -> None:
        """Clamp to the gait limits (and the transition speed), then rate-limit."""
        c = self.cfg
        tr = self._trans
        if self._gait == Gait.STAND or (tr is not None and tr.kind == "stop"):
            target = [0.0, 0.0, 0.0]
        else:
            lo, hi, vy_max, wz_max = c.limits(self._gait)
            if tr is not None:  # both gaits' limits during a switch
                lo2, hi2, vy2, wz2 = c.limits(tr.target)
                lo, hi = max(lo, lo2), min(hi, hi2)
                vy_max, wz_max = min(vy_max, vy2), min(wz_max, wz2)
            vx, vy, wz = self._cmd_raw
            target = [min(max(vx, lo), hi), min(max(vy, -vy_max), vy_max),
                      min(max(wz, -wz_max), wz_max)]
            if tr is not None:
                n = math.hypot(target[0], target[1])
                if n > c.transition_speed:
                    target[0] *= c.transition_speed / n
                    target[1] *= c.transition_speed / n
        acc = (c.accel_vx, c.accel_vy, c.accel_wz)
        for k in range(3):
            step = acc[k] * dt
            self._cmd_out[k] += min(max(target[k] - self._cmd_out[k], -step), step)

    def _progress_transition(self, dt: float, events: list[str]) -> None:
        tr = self._trans
        if tr is None or tr.stage != "slowing":
            return
        c = self.cfg
        if tr.kind == "stop":
            if max(abs(v) for v in self._cmd_out) <= c.stop_speed:
                tr.stage = "waiting"
            return
        if tr.target == Gait.TROT and c.terrain_exit_immediate and self._terrain_steep():
            # the slope is at most ~1 m ahead: no time to slow down first
            tr.stage = "accelerating"
            events.append(f"{self._terrain_reason()}: no speed reduction, time accelerator "
                          f"x{c.time_accelerator:g} until the next pair touch-down")
            return
        if math.hypot(self._cmd_out[0], self._cmd_out[1]) <= c.transition_speed + 1e-9:
            tr.settle += dt
            if tr.settle >= c.transition_settle_time - _EPS:
                tr.stage = "accelerating"
                events.append(f"speed reduced: time accelerator x{c.time_accelerator:g} "
                              "until the next pair touch-down")
        else:
            tr.settle = 0.0

    # ------------------------------------------------------------------ clock and legs

    def _duty(self) -> float:
        return self._timing.t_stand * self._f

    def _is_trot_duty(self) -> bool:
        return self._duty() >= 0.5 - 1e-9

    def _clock_rate(self) -> float:
        if self._gait == Gait.STAND:
            return 0.0
        tr = self._trans
        if tr is not None and tr.kind == "gait" and tr.stage == "accelerating":
            return self._f * self.cfg.time_accelerator
        return self._f

    def _update_contact_timers(self, dt: float) -> None:
        for i, leg in enumerate(self._legs):
            if self._contacts[i]:
                leg.no_contact_time = 0.0
                if leg.stance:
                    leg.had_contact = True
            else:
                leg.no_contact_time += dt

    def _advance(self, dt: float, events: list[str]) -> None:
        rate = self._clock_rate()
        tr = self._trans
        if tr is not None and tr.kind == "gait" and tr.stage == "accelerating":
            boundary = math.floor(self._phi * 2.0 + 1e-9) / 2.0 + 0.5
            if self._phi + rate * dt >= boundary - _EPS:
                used = (boundary - self._phi) / rate
                self._phi = boundary
                self._process_legs(rate, dt, events)
                self._switch_timing(events)
                self._phi += self._clock_rate() * max(0.0, dt - used)
                self._process_legs(self._clock_rate(), dt, events)
                return
        self._phi += rate * dt
        self._process_legs(rate, dt, events)

    def _switch_timing(self, events: list[str]) -> None:
        """Apply the new gait's timing at a pair touch-down boundary (§2.3.4)."""
        tr = self._trans
        assert tr is not None
        self._gait = tr.target
        self._timing = self.cfg.timing(tr.target)
        self._f = self.cfg.frequency(tr.target)
        self._trans = None
        self._reset_monitor()
        msg = f"switched to {_GAIT_TEXT[tr.target]} at cycle phase {self._phi % 1.0:.3f}"
        events.append(msg)

    def _seg_end(self, leg: _Leg) -> float:
        return leg.td_nominal + self._duty() if leg.stance else leg.td_nominal

    def _leg_phase(self, leg: _Leg) -> float:
        if self._gait == Gait.STAND:
            return 0.0
        end = self._seg_end(leg)
        span = end - leg.seg_start
        if span <= _EPS:
            return 1.0
        return min(1.0, max(0.0, (self._phi - leg.seg_start) / span))

    def _liftoff_allowed(self, i: int) -> bool:
        tr = self._trans
        if tr is not None and tr.kind == "stop" and tr.stage == "waiting":
            return False
        if self._is_trot_duty():
            return all(self._legs[j].stance for j in _other_pair(i))
        return True

    def _process_legs(self, rate: float, dt: float, events: list[str]) -> None:
        c = self.cfg
        phi = self._phi
        for _ in range(4):
            changed = False
            for i, leg in enumerate(self._legs):  # touch-downs first
                if leg.stance:
                    continue
                end = leg.td_nominal
                contact = self._contacts[i]
                if phi < end - _EPS:
                    if contact and self._leg_phase(leg) >= c.early_touchdown_phase:
                        self._to_stance(leg, phi, contact)
                        events.append(f"early touch-down {LEG_NAMES[i]}")
                        changed = True
                    continue
                waited = (phi - end) / rate if rate > 0.0 else 0.0
                if contact or waited >= c.late_touchdown_wait - _EPS:
                    if not contact and c.late_touchdown_wait > 0.0:
                        events.append(f"late touch-down timeout {LEG_NAMES[i]}")
                    self._to_stance(leg, phi if leg.held else end, contact)
                    changed = True
                else:
                    leg.held = True
            for i, leg in enumerate(self._legs):  # then lift-offs
                if not leg.stance:
                    continue
                end = leg.td_nominal + self._duty()
                if phi < end - _EPS:
                    if leg.had_contact and leg.no_contact_time >= c.early_liftoff_debounce \
                            and not self._contacts[i]:
                        self._to_swing(leg, phi)
                        events.append(f"early lift-off {LEG_NAMES[i]}")
                        changed = True
                    continue
                if self._liftoff_allowed(i):
                    self._to_swing(leg, phi if leg.held else end)
                    changed = True
                else:
                    leg.held = True
            if not changed:
                break

    def _to_stance(self, leg: _Leg, start: float, contact: bool) -> None:
        leg.stance, leg.held, leg.seg_start = True, False, start
        leg.had_contact = contact
        leg.no_contact_time = 0.0

    def _to_swing(self, leg: _Leg, start: float) -> None:
        leg.stance, leg.held, leg.seg_start = False, False, start
        leg.td_nominal += 1.0
        leg.had_contact = False

    def _check_stopped(self, events: list[str]) -> None:
        tr = self._trans
        if tr is None or tr.kind != "stop" or tr.stage != "waiting":
            return
        if all(leg.stance for leg in self._legs):
            self._gait = Gait.STAND
            self._trans = None
            self._reset_monitor()
            for leg in self._legs:
                leg.held = False
            self._reason = f"{tr.reason}; stopped with both pairs down"
            events.append(self._reason)

    def _ramp_gains(self, dt: float) -> None:
        c = self.cfg
        for leg in self._legs:
            if leg.stance:
                T = c.gain_ramp_time_touchdown
                leg.gain = 1.0 if T <= 0.0 else min(1.0, leg.gain + dt / T)
            else:
                T = c.gain_ramp_time_liftoff
                leg.gain = 0.0 if T <= 0.0 else max(0.0, leg.gain - dt / T)

    # ------------------------------------------------------------------ output

    def _state(self, t: float, events: list[str], warnings: list[str]) -> GaitState:
        rate = self._clock_rate()
        phases, rates = [], []
        for leg in self._legs:
            phases.append(self._leg_phase(leg))
            span = self._seg_end(leg) - leg.seg_start
            held = leg.held or self._gait == Gait.STAND or phases[-1] >= 1.0
            rates.append(0.0 if held or span <= _EPS else rate / span)
        tr = self._trans
        tm = self._timing
        return GaitState(
            t=t, gait=self._gait, requested=self._request, step_frequency=self._f,
            clock_rate=rate, t_stand=tm.t_stand, t_swing=tm.t_swing, t_sky=tm.t_sky,
            v_takeoff=tm.v_to, v_touchdown=tm.v_td, cycle_phase=self._phi % 1.0,
            stance=tuple(leg.stance for leg in self._legs),  # type: ignore[arg-type]
            leg_phase=tuple(phases),  # type: ignore[arg-type]
            leg_phase_rate=tuple(rates),  # type: ignore[arg-type]
            gain_ramp=tuple(leg.gain for leg in self._legs),  # type: ignore[arg-type]
            transition_in_progress=tr is not None,
            transition_target=tr.target if tr is not None else self._gait,
            transition_reason=(f"{self._refusal}; last: {self._reason}" if self._refusal
                               else self._reason),
            cmd_vel=(self._cmd_out[0], self._cmd_out[1], self._cmd_out[2]),
            events=tuple(events), warnings=tuple(warnings),
            fallen=self._fall.latched, fall_reason=self._fall.reason,
        )


def _fall_input(odom: OdomState | None, contacts: Sequence[bool]) -> FallInput | None:
    """What the fall monitor judges: the estimate as given (a non-finite one is a
    divergence, not 'no estimate'), or None without one."""
    if odom is None:
        return None
    try:
        vals = [float(v) for v in (*odom.orientation, *odom.lin_vel)]
    except (TypeError, ValueError):
        vals = [math.nan]
    if all(math.isfinite(v) for v in vals):
        roll, pitch, _ = odom.rpy()
        speed = math.sqrt(sum(float(v) ** 2 for v in odom.lin_vel))
    else:
        roll = pitch = speed = math.nan
    h = odom.height_above_ground
    return FallInput(roll, pitch, None if h is None else float(h), speed, contacts)


__all__ = [
    "G1", "G2", "LEG_NAMES", "LEG_OFFSET", "Gait", "GaitFsm", "GaitFsmConfig", "GaitRequest",
    "GaitState", "OdomState", "Timing", "default_config_path", "flight_timing",
    "heights_from_velocities", "load_gait_fsm_config", "quat_to_rpy", "rpy_to_quat",
]
