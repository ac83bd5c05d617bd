"""Unit tests of scalf_gait_fsm.terrain_ahead (the §2.3.4 (b) terrain condition) and of the
gait FSM fed by it: inclination from synthetic range readings, bad readings, AUTO entry and
exit, the geometry against the sim's model, and one short in-process run in the slope world."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Callable

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scalf_description.params import load_robot_params
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_types import Gait, OdomState, RequestedGait
from scalf_gait_fsm.terrain_ahead import (
    INVALID_KINDS, TerrainAhead, TerrainAheadConfig, load_terrain_ahead_config)

CONFIG = Path(__file__).resolve().parents[2] / "src/scalf_gait_fsm/config/gait_fsm.yaml"
ROBOT = load_robot_params()
CFG = load_terrain_ahead_config(CONFIG)
HIP_X = float(ROBOT.hip_positions[0][0])  # front hips in base_link [m]
HIP_Z = float(ROBOT.hip_positions[0][2])
H = ROBOT.stand_height
DT = 0.002
PSI = GaitFsmConfig().psi_limp


def _converter(cfg: TerrainAheadConfig = CFG) -> TerrainAhead:
    return TerrainAhead.from_robot(cfg, ROBOT)


def _quat_wxyz(roll: float, pitch: float, yaw: float) -> tuple[float, ...]:
    x, y, z, w = Rotation.from_euler("ZYX", [yaw, pitch, roll]).as_quat()
    return (w, x, y, z)


def ramp(start: float, deg: float) -> Callable[[float], float]:
    """Ground height [m] at distance u along the heading: flat, then a ramp from `start`."""
    slope = math.tan(math.radians(deg))
    return lambda u: max(0.0, (u - start) * slope) if deg > 0 else min(0.0, (u - start) * slope)


def cast(ground: Callable[[float], float], h: float, roll: float = 0.0, pitch: float = 0.0,
         yaw: float = 0.0, cfg: TerrainAheadConfig = CFG) -> float:
    """Range the sim's sensor would read: the torso at height h above the ground under it
    (the origin), the terrain z = ground(u), u along the heading. Marched and bisected, an
    implementation independent of the converter's."""
    R = Rotation.from_euler("ZYX", [yaw, pitch, roll])
    p = np.array([0.0, 0.0, ground(0.0) + h]) + R.apply([cfg.range_position_x, 0.0,
                                                         cfg.range_position_z])
    d = R.apply([math.cos(cfg.range_pitch), 0.0, -math.sin(cfg.range_pitch)])
    heading = np.array([math.cos(yaw), math.sin(yaw), 0.0])

    def above(r: float) -> float:
        q = p + r * d
        return q[2] - ground(float(q @ heading))
    r0, step = 0.0, 0.001
    while above(r0 + step) > 0.0:
        r0 += step
        if r0 > 20.0:
            return math.inf
    lo, hi = r0, r0 + step
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if above(mid) > 0.0 else (lo, mid)
    return 0.5 * (lo + hi)


# --------------------------------------------------------------------------- geometry


def test_geometry_matches_the_sim_model() -> None:
    """The converter's sensor pose is the sim's range site (scalf_sim.mjcf), and a reading
    of the sim on flat ground at the stand is the flat-ground range of that pose."""
    mujoco = pytest.importorskip("mujoco")
    from scalf_sim import mjcf
    from scalf_sim.sim_core import SimCore

    m = mjcf.load_model("flat", ROBOT)
    sid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "range")
    assert mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.site_bodyid[sid]) == "torso"
    assert m.site_pos[sid] == pytest.approx([CFG.range_position_x, 0.0, CFG.range_position_z])
    z_axis = Rotation.from_quat(np.roll(m.site_quat[sid], -1)).apply([0.0, 0.0, 1.0])
    assert z_axis == pytest.approx([math.cos(CFG.range_pitch), 0.0,
                                    -math.sin(CFG.range_pitch)], abs=1e-9)
    sim = SimCore("flat", robot_params=ROBOT, spawn="stand", spawn_drop=0.0)
    gt = sim.ground_truth()
    q = np.asarray(gt.quat, dtype=float)
    rng = sim.terrain_range()
    reading = _converter().update(0.0, rng, tuple(q), float(gt.position[2]), 0.0)
    print(f"sim at the stand: range {rng:.4f} m, slope ahead {reading.ahead:.2e} rad")
    assert rng == pytest.approx(cast(ramp(100.0, 10.0), float(gt.position[2])), abs=2e-3)
    assert abs(reading.ahead) < 2e-3


# --------------------------------------------------------------------------- inclination


@pytest.mark.parametrize("h,roll,pitch,yaw", [(H, 0.0, 0.0, 0.0), (0.75, 0.0, 0.05, 1.0),
                                              (0.86, 0.04, -0.06, -2.5), (H, -0.1, 0.2, 0.3)])
def test_flat_ground_gives_zero(h: float, roll: float, pitch: float, yaw: float) -> None:
    rng = cast(ramp(100.0, 10.0), h, roll, pitch, yaw)
    r = _converter().update(0.0, rng, _quat_wxyz(roll, pitch, yaw), h, 0.0)
    assert r.status == "ok" and r.ahead_known
    assert abs(r.ahead) < 1e-6 and r.inclination == pytest.approx(0.0, abs=1e-6)
    assert r.run > 0.5 and abs(r.rise) < 1e-6


@pytest.mark.parametrize("deg", [20.0, -20.0, 30.0])
def test_ramp_at_the_front_hips_gives_its_inclination(deg: float) -> None:
    """The front hips at the foot of a ramp: the slope ahead is the ramp's (uphill > 0)."""
    for pitch in (0.0, 0.05, -0.05):
        hx = HIP_X * math.cos(pitch) + HIP_Z * math.sin(pitch)  # the hips along the heading
        rng = cast(ramp(hx, deg), H, pitch=pitch)
        r = _converter().update(0.0, rng, _quat_wxyz(0.0, pitch, 0.0), H, 0.0)
        assert math.degrees(r.ahead) == pytest.approx(deg, abs=1e-3)
        assert r.inclination == pytest.approx(abs(math.radians(deg)), abs=1e-5)


def test_ramp_ahead_rises_as_it_nears_and_trips_psi_limp() -> None:
    """A 20 deg ramp: the slope ahead grows from 0 while the ramp nears the front hips and
    passes psi_limp 0.7 m before them (the distance docs/architecture.md §5 quotes)."""
    conv = _converter()
    dists = np.arange(2.0, -0.001, -0.01)  # ramp start ahead of the front hips [m]
    ahead = [conv.update(0.0, cast(ramp(HIP_X + d, 20.0), H), (1, 0, 0, 0), H, 0.0).ahead
             for d in dists]
    assert all(abs(a) < 1e-6 for a, d in zip(ahead, dists) if d > 1.6)  # beam short of it
    assert all(b >= a - 1e-9 for a, b in zip(ahead, ahead[1:]))
    trip = next(d for a, d in zip(ahead, dists) if a > PSI)
    print(f"20 deg ramp: slope ahead > psi_limp with the ramp {trip:.2f} m ahead")
    assert 0.65 <= trip <= 0.78
    assert math.degrees(ahead[-1]) == pytest.approx(20.0, abs=1e-3)


def test_on_a_slope_the_ahead_slope_uses_the_terrain_pitch_under_the_feet() -> None:
    """On a 20 deg ramp, torso pitched with it, the estimator's terrain pitch (uphill < 0)
    places the ground under the front hips: the slope ahead is the ramp's."""
    th = math.radians(20.0)
    ground = ramp(-5.0, 20.0)
    for pitch in (-th, -0.7 * th, 0.0):
        rng = cast(ground, H, pitch=pitch)
        r = _converter().update(0.0, rng, _quat_wxyz(0.0, pitch, 0.0), H, -th)
        assert r.ahead == pytest.approx(th, abs=1e-6)
        assert r.feet == pytest.approx(th)


def test_inclination_is_the_larger_of_ahead_and_under_the_feet() -> None:
    conv = _converter()
    flat = cast(ramp(100.0, 10.0), H)
    assert conv.update(0.0, flat, (1, 0, 0, 0), H, 0.2).inclination == pytest.approx(0.2)
    assert conv.update(0.0, flat, (1, 0, 0, 0), H, -0.2).inclination == pytest.approx(0.2)
    steep = cast(ramp(HIP_X, 20.0), H)
    r = conv.update(0.0, steep, (1, 0, 0, 0), H, 0.05)
    assert r.ahead > 0.3 and r.inclination == r.ahead and r.feet == 0.05


# --------------------------------------------------------------------------- bad readings


@pytest.mark.parametrize("rng,kind", [(math.nan, "nan"), (math.inf, "no_return"),
                                      (-1.0, "below_min"), (0.01, "below_min"),
                                      (12.0, "above_max"), (None, "missing"),
                                      (0.1, "short_run")])
def test_bad_readings_are_counted_held_then_unknown(rng: float | None, kind: str) -> None:
    conv = _converter()
    steep = cast(ramp(HIP_X, 20.0), H)
    good = conv.update(0.0, steep, (1, 0, 0, 0), H, 0.01)
    assert good.status == "ok" and conv.invalid_total() == 0
    held = conv.update(CFG.range_hold_time - 0.01, rng, (1, 0, 0, 0), H, 0.01)
    assert held.status == f"held ({kind})" and held.ahead == good.ahead  # held
    assert held.inclination == good.inclination > 0.3
    late = conv.update(CFG.range_hold_time + 0.01, rng, (1, 0, 0, 0), H, 0.01)
    assert late.status == kind and not late.ahead_known and late.ahead is None
    assert late.inclination == pytest.approx(0.01)  # under the feet only
    assert conv.counts[kind] == 2 and conv.invalid_total() == 2
    assert set(conv.counts) == set(INVALID_KINDS)


def test_bad_torso_state_and_no_terrain_pitch() -> None:
    conv = _converter()
    flat = cast(ramp(100.0, 10.0), H)
    r = conv.update(0.0, flat, (0.0, 0.0, 0.0, 0.0), H, 0.0)
    assert r.status == "bad_state" and r.ahead is None and conv.counts["bad_state"] == 1
    r = conv.update(1.0, flat, (1, 0, 0, 0), math.nan, 0.0)
    assert r.status == "bad_state"
    r = conv.update(2.0, flat, (1, 0, 0, 0), H, math.nan)  # slope ahead still known
    assert r.status == "ok" and r.feet is None and r.inclination == pytest.approx(0.0,
                                                                                 abs=1e-6)
    r = conv.update(3.0, math.nan, (1, 0, 0, 0), H, math.nan)
    assert r.inclination is None and r.feet is None


def test_config_rejects_unknown_and_bad_values() -> None:
    with pytest.raises(ValueError, match="unknown"):
        TerrainAheadConfig.from_mapping({"range_pitchh": 0.5})
    # the gait FSM's keys in the same file are not this config's, and not an error
    assert TerrainAheadConfig.from_mapping({"psi_limp": 0.1}) == TerrainAheadConfig()
    with pytest.raises(ValueError, match="unknown"):
        GaitFsmConfig.from_mapping({"range_pitchh": 0.5})
    assert GaitFsmConfig.from_mapping({"range_pitch": 0.4}) == GaitFsmConfig()
    for bad in ({"range_pitch": 0.0}, {"range_pitch": 1.6}, {"range_min": 11.0},
                {"range_hold_time": -1.0}, {"range_max": math.inf}, {"range_min": "a"}):
        with pytest.raises(ValueError):
            TerrainAheadConfig.from_mapping(bad)


# --------------------------------------------------------------------------- FSM


class _Run:
    """Steps a GaitFsm with ideal contacts and a steady torso; the terrain inclination comes
    from synthetic range readings through the converter."""

    def __init__(self, cfg: GaitFsmConfig | None = None) -> None:
        self.fsm = GaitFsm(cfg or GaitFsmConfig())
        self.conv = _converter()
        self.t = 0.0
        self.st = None
        self.log: list = []

    def run(self, seconds: float, request, vx: float, rng: Callable[[float], float | None],
            until=None):
        for _ in range(int(round(seconds / DT))):
            self.t += DT
            r = self.conv.update(self.t, rng(self.t), (1, 0, 0, 0), H, 0.0)
            v = self.st.cmd_vel if self.st is not None else (0.0, 0.0, 0.0)
            odom = OdomState(lin_vel=(v[0], v[1], 0.0), ang_vel=(0.0, 0.0, v[2]),
                             terrain_inclination=r.inclination,
                             terrain_ahead_known=r.ahead_known)
            c = self.st.stance if self.st else (True,) * 4
            self.st = self.fsm.step(self.t, DT, c, request, (vx, 0.0, 0.0), odom)
            self.log.append((self.t, r, self.st))
            if until is not None and until(self.st):
                break
        return self.st


FLAT = cast(ramp(100.0, 10.0), H)
RAMP_20_AT_HIPS = cast(ramp(HIP_X + 0.3, 20.0), H)  # a 20 deg ramp 0.3 m ahead


def _flying(cfg: GaitFsmConfig | None = None) -> _Run:
    r = _Run(cfg)
    r.run(8.0, RequestedGait.AUTO, 2.5, lambda t: FLAT,
          until=lambda s: s.gait == Gait.FLYING_TROT and not s.transition_in_progress)
    assert r.st.gait == Gait.FLYING_TROT
    assert max(x[1].inclination for x in r.log) < 1e-6
    return r


def test_auto_never_enters_flying_trot_with_a_slope_ahead() -> None:
    r = _Run()
    st = r.run(10.0, RequestedGait.AUTO, 2.5, lambda t: RAMP_20_AT_HIPS)
    assert all(x[1].inclination > PSI for x in r.log)  # the stimulus, every tick
    assert all(x[2].gait != Gait.FLYING_TROT for x in r.log)
    assert st.gait == Gait.TROT and st.cmd_vel[0] == pytest.approx(2.5)  # fast enough
    assert "flying trot refused: terrain inclination" in st.transition_reason
    assert "psi_limp" in st.transition_reason


def test_auto_leaves_flying_trot_when_a_slope_appears_without_slowing_first() -> None:
    cfg = GaitFsmConfig()
    r = _flying(cfg)
    r.run(2.0, RequestedGait.AUTO, 2.5, lambda t: FLAT)
    t0 = r.t
    n0 = len(r.log)
    st = r.run(2.0, RequestedGait.AUTO, 2.5, lambda t: RAMP_20_AT_HIPS,
               until=lambda s: s.gait == Gait.TROT)
    assert st.gait == Gait.TROT
    assert "safety: terrain inclination" in st.transition_reason
    # at most the debounce and half a cycle on the accelerated clock, plus a tick
    limit = (cfg.safety_debounce + 0.5 / (cfg.flying_trot_step_frequency
                                          * cfg.time_accelerator) + 2 * DT)
    print(f"terrain exit: {r.t - t0:.3f} s (limit {limit:.3f} s), command at the switch "
          f"{st.cmd_vel[0]:.2f} m/s")
    assert r.t - t0 <= limit
    assert st.cmd_vel[0] > 2.0  # not slowed to transition_speed first
    assert any("no speed reduction" in e for x in r.log[n0:] for e in x[2].events)
    # and it stays in trot while the slope is there
    r.run(3.0, RequestedGait.AUTO, 2.5, lambda t: RAMP_20_AT_HIPS)
    assert all(x[2].gait == Gait.TROT for x in r.log[-int(3.0 / DT):])


def test_terrain_exit_with_the_speed_reduction_takes_over_a_second() -> None:
    """terrain_exit_immediate off: the exit of Fig. 6 (slow to transition_speed first) is
    too slow for the range the beam sees (docs/architecture.md §5)."""
    cfg = dataclasses.replace(GaitFsmConfig(), terrain_exit_immediate=False)
    r = _flying(cfg)
    r.run(2.0, RequestedGait.AUTO, 2.5, lambda t: FLAT)
    t0 = r.t
    st = r.run(4.0, RequestedGait.AUTO, 2.5, lambda t: RAMP_20_AT_HIPS,
               until=lambda s: s.gait == Gait.TROT)
    assert st.gait == Gait.TROT and "safety: terrain inclination" in st.transition_reason
    assert r.t - t0 > (2.5 - cfg.transition_speed) / cfg.accel_vx


def test_missing_readings_only_block_when_the_sensor_is_required() -> None:
    r = _flying()
    st = r.run(2.0, RequestedGait.AUTO, 2.5, lambda t: math.inf)  # no return: unknown ahead
    assert st.gait == Gait.FLYING_TROT and r.conv.counts["no_return"] > 0
    cfg = dataclasses.replace(GaitFsmConfig(), terrain_sensor_required=True)
    r = _flying(cfg)
    st = r.run(2.0, RequestedGait.AUTO, 2.5, lambda t: math.nan,
               until=lambda s: s.gait == Gait.TROT)
    assert st.gait == Gait.TROT
    assert "no terrain inclination measurement ahead" in st.transition_reason
    # held over a short dropout: no exit within range_hold_time
    r = _flying(cfg)
    st = r.run(CFG.range_hold_time * 0.8, RequestedGait.AUTO, 2.5, lambda t: math.nan)
    assert st.gait == Gait.FLYING_TROT


# --------------------------------------------------------------------------- in-process


def test_in_process_slope_world_range_sees_the_ramp() -> None:
    """Slope world (30 deg ramp from x = 3 m), trot at 1 m/s until the front hips reach the
    ramp: the slope ahead stays ~0 while the beam is short of the ramp and rises above
    psi_limp before the hips get there; the value from the estimate agrees with the same
    reading placed with the true pose (the ground under the torso is flat there)."""
    pytest.importorskip("mujoco")
    from scalf_tools.inprocess import InProcessHarness

    h = InProcessHarness(world="slope", spawn="stand")
    h.request, h.cmd_vel = "trot", (1.0, 0.0, 0.0)
    ramp_x = 3.0  # scalf_sim.mjcf._slope: run_in
    truth_conv = _converter()
    rows = []  # (torso x, slope ahead from the estimate, from the true pose)
    while h.tick_index * h.dt < 6.0:
        rng = float(np.float32(h.sim.terrain_range()))  # the reading tick() passes on
        log = h.tick()
        r = log.extra["terrain"]
        x = float(log.gt_position[0])
        if r is not None:
            assert r.status == "ok", r.status
            truth = truth_conv.update(log.t, rng, tuple(log.gt_quat),
                                      float(log.gt_position[2]), 0.0)
            rows.append((x, r.ahead, truth.ahead))
        if x + HIP_X >= ramp_x:
            break
    assert rows and rows[-1][0] + HIP_X >= ramp_x, "did not reach the ramp in 6 s"
    xs, ahead, true_ahead = (np.array(c) for c in zip(*rows))
    marks = [int(np.argmax(xs >= m)) for m in np.arange(0.0, xs[-1], 0.25)] + [len(xs) - 1]
    print("slope world, front hips' distance to the ramp [m]: slope ahead [deg] = "
          + ", ".join(f"{ramp_x - xs[i] - HIP_X:.2f}: {math.degrees(ahead[i]):.1f}"
                      for i in marks))
    err = np.abs(ahead - true_ahead)
    print(f"estimate vs true pose: max difference {err.max():.4f} rad")
    assert err.max() < 0.02
    short = xs + HIP_X + 1.6 < ramp_x   # the flat-ground footprint short of the ramp
    assert short.sum() > 100 and np.abs(ahead[short]).max() < 0.02
    near = xs + HIP_X > ramp_x - 0.5    # the last 0.5 m (the trip is 0.9 m before)
    assert near.sum() > 50 and ahead[near].min() > PSI
    assert math.degrees(ahead[-1]) > 25.0
