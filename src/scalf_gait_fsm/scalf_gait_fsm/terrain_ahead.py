"""Terrain inclination ahead from the downward range sensor (paper §2.3.4 (b)). No rclpy.

The paper judges whether the terrain suits flying trot "by the laser placed downward 30 deg
in front of the robot". The sensor sits on the torso at `range_position_x/z` (base_link) and
looks `range_pitch` below the body x axis. With the estimated attitude and the torso height
above the ground under it (/torso_state), a reading r places the beam's footprint at

    hit = p_s + r d            (p_s, d: sensor position and beam direction rotated to the
                                yaw-aligned frame; z up, x along the heading)

On flat ground at that height and attitude the footprint is on the ground, z_hit = -h. The
inclination ahead is the slope of the line from the ground under the front hips (robot
parameters, `hip_positions`; the ground there from h and the estimator's terrain pitch under
the feet) to the footprint: atan2(z_hit - z_ref, x_hit - x_ref), uphill > 0. The FSM's
terrain inclination (`OdomState.terrain_inclination`) is the larger magnitude of the slope
ahead and the terrain pitch under the feet.

Readings that are NaN, no return (+inf), below `range_min` or above `range_max`, or that
give a footprint less than `range_min_run` ahead of the front hips, an unusable torso state
and no reading at all (None) are invalid: each kind is counted, and the last valid slope
ahead is held for `range_hold_time`; after that the slope ahead is unknown (`ahead` None)
and the inclination is the one under the feet only.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

from scalf_description.config_loader import config_from_mapping, params_section

# Kinds of invalid input, in the order they are checked (keys of TerrainAhead.counts).
INVALID_KINDS: tuple[str, ...] = ("nan", "no_return", "below_min", "above_max",
                                  "short_run", "bad_state", "missing")


@dataclass(frozen=True)
class TerrainAheadConfig:
    """Range sensor geometry and reading limits (config/gait_fsm.yaml, same names)."""

    range_pitch: float = 0.5235987755982988  # [rad] beam below the body x axis (30 deg)
    range_position_x: float = 0.705          # [m] sensor in base_link, forward
    range_position_z: float = 0.0            # [m] sensor in base_link, up
    range_min: float = 0.05                  # [m] shorter readings are invalid
    range_max: float = 10.0                  # [m] longer readings are invalid
    range_min_run: float = 0.3               # [m] footprint at least this far ahead of the hips
    range_hold_time: float = 0.1             # [s] last valid slope ahead kept over bad readings
    range_timeout: float = 0.01              # [s] node: newest reading older = none

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> TerrainAheadConfig:
        """From gait_fsm.yaml's mapping (/**: ros__parameters:) or a flat mapping: takes its
        own keys, ignores the gait FSM's, rejects the rest (typos must not pass)."""
        from scalf_gait_fsm.gait_config import GaitFsmConfig, _IGNORED_KEYS

        return config_from_mapping(cls, params_section(m), ignore=_IGNORED_KEYS | {
            f.name for f in fields(GaitFsmConfig)})

    def validate(self) -> None:
        """Raise ValueError on values that cannot describe a downward range sensor."""
        for f in fields(self):
            if not math.isfinite(getattr(self, f.name)):
                raise ValueError(f"TerrainAheadConfig: {f.name} must be finite")
        if not 0.0 < self.range_pitch < math.pi / 2:
            raise ValueError("TerrainAheadConfig: range_pitch must be in (0, pi/2) rad "
                             "(a beam looking down and forward)")
        if not 0.0 <= self.range_min < self.range_max:
            raise ValueError("TerrainAheadConfig: need 0 <= range_min < range_max")
        for name in ("range_min_run", "range_hold_time", "range_timeout"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"TerrainAheadConfig: {name} must be >= 0")


def load_terrain_ahead_config(path: str | Path | None = None) -> TerrainAheadConfig:
    """Read the range sensor entries of a gait_fsm.yaml (default: the gait FSM's) into a
    validated config."""
    from scalf_gait_fsm.gait_config import read_config_file

    return TerrainAheadConfig.from_mapping(read_config_file(path))


@dataclass(frozen=True)
class TerrainReading:
    """What one range reading says about the terrain (angles in rad)."""

    inclination: float | None  # max(|ahead|, |feet|) for OdomState.terrain_inclination
    ahead: float | None        # slope ahead, uphill > 0; None: no valid or held reading
    feet: float | None         # |terrain pitch| under the feet; None: not finite
    status: str                # "ok", an INVALID_KINDS entry, or "held (<kind>)"
    run: float | None = None   # footprint ahead of the ground under the front hips [m]
    rise: float | None = None  # footprint above that ground [m]

    @property
    def ahead_known(self) -> bool:
        """A valid (or held) reading gave the slope ahead."""
        return self.ahead is not None


def _rotation(q_wxyz: Sequence[float]) -> tuple[tuple[float, ...], ...] | None:
    """Rotation matrix (base_link -> odom) of a (w, x, y, z) quaternion; None if invalid."""
    w, x, y, z = (float(v) for v in q_wxyz)
    n = math.sqrt(w * w + x * x + y * y + z * z)
    if not math.isfinite(n) or n <= 0.0:
        return None
    w, x, y, z = w / n, x / n, y / n, z / n
    return ((1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)),
            (2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)),
            (2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)))


def footprint(cfg: TerrainAheadConfig, front_hip: tuple[float, float], rng: float,
              q_wxyz: Sequence[float], height: float,
              terrain_pitch: float) -> tuple[float, float] | None:
    """(run, rise) of the beam footprint from the ground under the front hips [m], in the
    yaw-aligned frame (run along the heading, rise up); None if the state is not usable.

    rng: a valid reading [m]; front_hip: (x, z) of the front hips in base_link [m];
    height: torso height above the ground under it [m]; terrain_pitch: the estimator's
    slope under the feet, REP-103 (uphill < 0) [rad]: the ground rises by
    -tan(terrain_pitch) per metre ahead of the torso."""
    R = _rotation(q_wxyz)
    if R is None or not (math.isfinite(height) and math.isfinite(terrain_pitch)):
        return None
    heading = math.atan2(R[1][0], R[0][0])
    ch, sh = math.cos(heading), math.sin(heading)

    def fwd_up(bx: float, bz: float) -> tuple[float, float]:
        """A base_link vector (bx, 0, bz) along the heading and up."""
        vx = R[0][0] * bx + R[0][2] * bz
        vy = R[1][0] * bx + R[1][2] * bz
        vz = R[2][0] * bx + R[2][2] * bz
        return ch * vx + sh * vy, vz

    sx, sz = fwd_up(cfg.range_position_x, cfg.range_position_z)
    dx, dz = fwd_up(math.cos(cfg.range_pitch), -math.sin(cfg.range_pitch))
    hx, _ = fwd_up(front_hip[0], front_hip[1])
    hit_x, hit_z = sx + rng * dx, sz + rng * dz          # torso-relative, z up
    ref_z = -height - math.tan(terrain_pitch) * hx       # ground under the front hips
    return hit_x - hx, hit_z - ref_z


class TerrainAhead:
    """Stateful converter of range readings: validity, counts, hold of the last valid slope.

    Call update() once per FSM step with that tick's reading; the node and the in-process
    harness use this one class, so they give the same inclination."""

    def __init__(self, cfg: TerrainAheadConfig, front_hip: tuple[float, float]) -> None:
        cfg.validate()
        if not all(math.isfinite(v) for v in front_hip):
            raise ValueError(f"TerrainAhead: front_hip must be finite, got {front_hip!r}")
        self.cfg = cfg
        self.front_hip = (float(front_hip[0]), float(front_hip[1]))
        self.counts: dict[str, int] = {k: 0 for k in INVALID_KINDS}
        self._last_ahead: float | None = None
        self._last_t: float | None = None

    @classmethod
    def from_robot(cls, cfg: TerrainAheadConfig, robot: Any) -> TerrainAhead:
        """With the front hips (RF, LF mean) of a RobotParams."""
        hips = robot.hip_positions
        return cls(cfg, (float(hips[0][0] + hips[1][0]) / 2.0,
                         float(hips[0][2] + hips[1][2]) / 2.0))

    def _kind(self, rng: float | None) -> str:
        if rng is None:
            return "missing"
        if math.isnan(rng):
            return "nan"
        if rng == math.inf:
            return "no_return"
        if rng < self.cfg.range_min:
            return "below_min"
        if rng > self.cfg.range_max:
            return "above_max"
        return "ok"

    def update(self, t: float, rng: float | None, q_wxyz: Sequence[float], height: float,
               terrain_pitch: float) -> TerrainReading:
        """Reading rng [m] at time t [s] (None: no reading this tick) with the torso state
        of the same tick. Returns the inclinations; invalid readings are counted."""
        c = self.cfg
        feet = abs(terrain_pitch) if math.isfinite(terrain_pitch) else None
        kind = self._kind(None if rng is None else float(rng))
        run = rise = None
        if kind == "ok":
            fp = footprint(c, self.front_hip, float(rng), q_wxyz, height,
                           terrain_pitch if feet is not None else 0.0)
            if fp is None:
                kind = "bad_state"
            elif fp[0] < c.range_min_run:
                kind = "short_run"
            else:
                run, rise = fp
        if kind == "ok":
            ahead: float | None = math.atan2(rise, run)
            self._last_ahead, self._last_t = ahead, t
        else:
            self.counts[kind] += 1
            held = (self._last_t is not None and t - self._last_t <= c.range_hold_time + 1e-9)
            ahead = self._last_ahead if held else None
            if held:
                kind = f"held ({kind})"
        parts = [abs(v) for v in (ahead, feet) if v is not None]
        return TerrainReading(inclination=max(parts) if parts else None, ahead=ahead,
                              feet=feet, status=kind, run=run, rise=rise)

    def invalid_total(self) -> int:
        """Invalid readings so far."""
        return sum(self.counts.values())


__all__ = ["INVALID_KINDS", "TerrainAhead", "TerrainAheadConfig", "TerrainReading",
           "footprint", "load_terrain_ahead_config"]
