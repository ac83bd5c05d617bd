"""Sim profiles (pure Python, no rclpy): which sensor and actuator models SimCore runs.

- `ideal`: today's robot: MuJoCo's true readings, torques applied at once (the legacy
  `ImuNoise` of sim_core still applies on top, as before).
- `realistic`: the models of `sensor_models` and `actuator_model` with the numbers of the
  `realistic:` section of config/sim.yaml (each with its source there; docs/sim_profiles.md).

Every field of `SimProfile` is one declared parameter `realistic.<field>` of the sim node;
`param_specs()` builds that list, so the node, the YAML and the in-process harness share one
definition.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any, Mapping

PROFILES = ("ideal", "realistic")
SECTION = "realistic"  # the sim.yaml section (and parameter prefix) of the realistic numbers


def _f(unit: str, text: str, lo: float, hi: float) -> Any:
    """A profile field: its unit, description and allowed range (the node's descriptor)."""
    return field(default=0.0, metadata={"unit": unit, "text": text, "lo": lo, "hi": hi})


def _i(text: str, lo: int, hi: int) -> Any:
    return field(default=0, metadata={"unit": "control ticks", "text": text, "lo": lo, "hi": hi})


@dataclass(frozen=True)
class SimProfile:
    """The numbers of one profile (SI units, REP-103). The defaults are the ideal robot."""

    name: str = "ideal"
    # IMU (MTi-300-like); densities are converted with sigma = N sqrt(f_s), f_s = control rate
    imu_gyro_noise_density: float = _f("rad/s/sqrt(Hz)", "gyro white noise density", 0, 0.1)
    imu_gyro_bias_stability: float = _f("rad/s", "gyro bias Gauss-Markov std", 0, 0.1)
    imu_gyro_bias_time_constant: float = _f("s", "gyro bias correlation time", 0, 1e6)
    imu_gyro_turn_on_bias: float = _f("rad/s", "gyro turn-on bias, uniform +- this", 0, 0.5)
    imu_accel_noise_density: float = _f("m/s^2/sqrt(Hz)", "accel white noise density", 0, 1)
    imu_accel_bias_stability: float = _f("m/s^2", "accel bias Gauss-Markov std", 0, 1)
    imu_accel_bias_time_constant: float = _f("s", "accel bias correlation time", 0, 1e6)
    imu_tilt_error: float = _f("rad", "AHRS roll/pitch error Gauss-Markov std", 0, 0.2)
    imu_tilt_error_time_constant: float = _f("s", "AHRS roll/pitch error correlation time",
                                             0, 1e6)
    imu_heading_error: float = _f("rad", "AHRS heading error Gauss-Markov std", 0, 0.5)
    imu_heading_error_time_constant: float = _f("s", "AHRS heading error correlation time",
                                                0, 1e6)
    imu_heading_drift_rate: float = _f("rad/s", "AHRS heading drift rate std (per run)", 0,
                                       0.01)
    imu_delay: float = _f("s", "IMU output delay (rounded to physics steps)", 0, 0.05)
    # joint sensors
    encoder_resolution: float = _f("rad", "joint encoder quantum, 0 = exact", 0, 0.1)
    effort_noise_fraction: float = _f("-", "effort sensor noise std / torque limit", 0, 0.2)
    # foot contact from force sensing
    contact_force_noise_fraction: float = _f("-", "contact force noise std / |force|", 0, 1)
    contact_force_noise_floor: float = _f("N", "contact force noise std floor, per axis", 0,
                                          1000)
    contact_delay_ticks: int = _i("contact force delay", 0, 50)
    contact_threshold: float = field(default=1.0, metadata={
        "unit": "N", "text": "contact flag = |measured force| above this", "lo": 0, "hi": 5000})
    # hydraulic actuators
    actuator_time_constant: float = _f("s", "torque first-order lag tau, 0 = none", 0, 1)
    actuator_delay_ticks: int = _i("transport delay of the torque command", 0, 50)
    # model mismatch the controller does not know (drawn once per SimCore)
    payload_mass_min: float = _f("kg", "payload on the torso, drawn from [min, max]", 0, 1000)
    payload_mass_max: float = _f("kg", "payload on the torso, drawn from [min, max]", 0, 1000)
    com_offset_max: float = _f("m", "torso COM offset, uniform in a ball of this radius", 0,
                               0.5)
    friction_min: float = _f("-", "ground friction drawn from [min, max]; 0 = not drawn", 0,
                             2)
    friction_max: float = _f("-", "ground friction drawn from [min, max]; 0 = not drawn", 0,
                             2)

    def __post_init__(self) -> None:
        if self.name not in PROFILES:
            raise ValueError(f"unknown profile {self.name!r}; known: {PROFILES}")
        for f in fields(self):
            if f.name == "name":
                continue
            v = getattr(self, f.name)
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (
                    math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"profile {self.name}: {f.name} must be a number in "
                                 f"[{lo}, {hi}] [{f.metadata['unit']}], got {v!r}")
            if f.type == "int" and v != int(v):
                raise ValueError(f"profile {self.name}: {f.name} must be an integer, got {v}")
        for a, b in (("payload_mass_min", "payload_mass_max"), ("friction_min", "friction_max")):
            if getattr(self, a) > getattr(self, b):
                raise ValueError(f"profile {self.name}: {a} > {b}")
        if (self.friction_min == 0.0) != (self.friction_max == 0.0):
            raise ValueError(f"profile {self.name}: friction_min and friction_max must both be "
                             "0 (not drawn) or both > 0")

    @property
    def is_ideal(self) -> bool:
        """True for the ideal robot (sim_core's original code paths)."""
        return self.name == "ideal"

    @classmethod
    def from_dict(cls, name: str, values: Mapping[str, Any]) -> "SimProfile":
        """A profile from {field: value}; every field is required, unknown keys are errors."""
        known = [f.name for f in fields(cls) if f.name != "name"]
        unknown = sorted(set(values) - set(known))
        missing = [k for k in known if k not in values]
        if unknown or missing:
            raise ValueError(f"profile {name}: unknown keys {unknown}, missing keys {missing}")
        kw = {f.name: (int(values[f.name]) if f.type == "int"
                       and float(values[f.name]).is_integer() else values[f.name])
              for f in fields(cls) if f.name != "name"}
        return cls(name=name, **kw)


def default_config_path() -> Path:
    """config/sim.yaml of scalf_sim (installed share, else the source tree)."""
    from scalf_description.params import package_config

    return package_config("scalf_sim", "sim.yaml", __file__)


def load_realistic_values(path: str | Path | None = None) -> dict[str, Any]:
    """The `realistic:` section of a sim params file (``/**: ros__parameters:``)."""
    from scalf_description.config_loader import params_section, read_params_file

    where, doc = read_params_file(path, default_config_path)
    section = params_section(doc, None, where=str(where), required=True).get(SECTION)
    if not isinstance(section, dict):
        raise ValueError(f"{where}: no '{SECTION}' section under ros__parameters")
    return dict(section)


def load_profile(profile: "str | SimProfile" = "ideal",
                 path: str | Path | None = None) -> SimProfile:
    """`ideal`, `realistic` (numbers from sim.yaml at `path`, default the package's), or a
    SimProfile passed through."""
    if isinstance(profile, SimProfile):
        return profile
    if profile == "ideal":
        return SimProfile()
    if profile == "realistic":
        return SimProfile.from_dict("realistic", load_realistic_values(path))
    raise ValueError(f"unknown profile {profile!r}; known: {PROFILES}")


def profile_from_params(params: Mapping[str, Any]) -> SimProfile:
    """The profile named by params['profile'], realistic from its `realistic.<field>` values
    (the sim node's declared parameters)."""
    name = params["profile"]
    if name != "realistic":
        return load_profile(name)
    pre = f"{SECTION}."
    return SimProfile.from_dict(name, {k[len(pre):]: v for k, v in params.items()
                                       if k.startswith(pre)})


def param_specs(path: str | Path | None = None) -> list[tuple[str, Any, str, float, float]]:
    """(name, default, description, lo, hi) of every `realistic.<field>` node parameter; the
    defaults are the package's sim.yaml values (a --params-file overrides them)."""
    values = load_realistic_values(path)
    out = []
    for f in fields(SimProfile):
        if f.name == "name":
            continue
        m = f.metadata
        default = values.get(f.name, f.default)
        default = int(default) if f.type == "int" else float(default)
        out.append((f"{SECTION}.{f.name}", default, f"realistic profile: {m['text']} "
                    f"[{m['unit']}]", m["lo"], m["hi"]))
    return out
