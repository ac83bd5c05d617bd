"""Configuration of the gait FSM (SCalf-III paper §2.2.1 eq. 1, §2.3.3, §2.3.4, §3.3).
No rclpy.

GaitFsmConfig holds every parameter of config/gait_fsm.yaml (same names) and checks them,
including eq. 1 for both gaits; the functions find and read that file.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping

from scalf_description.config_loader import config_from_mapping, params_section, read_params_file
from scalf_gait_fsm.fall_monitor import FallLimits
from scalf_gait_fsm.gait_timing import Timing, flight_timing
from scalf_gait_fsm.gait_types import Gait, _parse_request

_PACKAGE = "scalf_gait_fsm"
_IGNORED_KEYS = frozenset({"use_sim_time"})  # node parameters that are not FSM config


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
        from scalf_gait_fsm.terrain_ahead import TerrainAheadConfig  # same file, own keys

        return config_from_mapping(cls, params_section(m), ignore=_IGNORED_KEYS | {
            f.name for f in fields(TerrainAheadConfig)})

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
    return read_params_file(path, default_config_path)[1]


def load_gait_fsm_config(path: str | Path | None = None) -> GaitFsmConfig:
    """Read a gait_fsm.yaml (/**: ros__parameters:) into a validated GaitFsmConfig."""
    return GaitFsmConfig.from_mapping(read_config_file(path))


__all__ = ["GaitFsmConfig", "default_config_path", "load_gait_fsm_config", "read_config_file"]
