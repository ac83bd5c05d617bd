"""Unit tests of scalf_planner.planner_core: eq. 2-6, torso targets, terrain adaptation."""
from __future__ import annotations

import math
from dataclasses import fields, replace

import numpy as np
import pytest
import yaml

from scalf_description.params import load_robot_params
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_timing import Timing, flight_timing
from scalf_gait_fsm.gait_types import (
    Gait,
    GaitFsmOutput,
    OdomState,
    RequestedGait,
    rpy_to_quat,
)
from scalf_planner.planner_core import (
    PlannerConfig,
    PlannerCore,
    cubic_segment,
    default_config_path,
    hip_velocity,
    load_planner_config,
    raibert_foot,
    swing_z,
    z_keypoints,
)

DT = 0.002
G = 9.81
RP = load_robot_params()
CFG = PlannerConfig()


# --------------------------------------------------------------------------- eq. 6


@pytest.mark.parametrize("y0,yd0,y1,yd1,T", [(0.0, 0.0, 1.0, 0.0, 0.5),
                                             (-0.7, -0.44, -0.6, 1.2, 0.07),
                                             (2.0, 3.0, -1.0, -2.0, 1.3)])
def test_cubic_segment_endpoint_conditions(y0: float, yd0: float, y1: float, yd1: float,
                                           T: float) -> None:
    assert cubic_segment(y0, yd0, y1, yd1, T, 0.0) == pytest.approx((y0, yd0))
    assert cubic_segment(y0, yd0, y1, yd1, T, T) == pytest.approx((y1, yd1))
    h = 1e-6
    for t in (0.2 * T, 0.5 * T, 0.9 * T):  # the velocity is the derivative of the position
        num = (cubic_segment(y0, yd0, y1, yd1, T, t + h)[0]
               - cubic_segment(y0, yd0, y1, yd1, T, t - h)[0]) / (2 * h)
        assert cubic_segment(y0, yd0, y1, yd1, T, t)[1] == pytest.approx(num, rel=1e-6,
                                                                        abs=1e-6)
    assert cubic_segment(y0, yd0, y1, yd1, T, 2 * T) == pytest.approx((y1, yd1))  # clipped


def test_cubic_segment_reproduces_constant_acceleration_and_arrays() -> None:
    a, v0, T = -4.0, 2.0, 0.6  # y = v0 t + a t^2 / 2 is cubic with k_a = 0
    y1, yd1 = v0 * T + 0.5 * a * T * T, v0 + a * T
    for t in np.linspace(0, T, 7):
        assert cubic_segment(0.0, v0, y1, yd1, T, t) == pytest.approx(
            (v0 * t + 0.5 * a * t * t, v0 + a * t))
    y, yd = cubic_segment(np.zeros(2), np.array([1.0, -1.0]), np.ones(2), np.zeros(2), 1.0, 1.0)
    assert np.allclose(y, 1.0) and np.allclose(yd, 0.0)
    assert cubic_segment(1.0, 2.0, 3.0, 4.0, 0.0, 0.0) == (3.0, 4.0)
    with pytest.raises(ValueError):
        cubic_segment(0.0, 0.0, 1.0, 0.0, -1.0, 0.0)


# --------------------------------------------------------------------------- eq. 3-5


def _kp(tm: Timing, H_to: float = 0.0) -> object:
    return z_keypoints(tm, RP.leg_stand_z, H_to, CFG.swing_height, CFG.lambda_0, CFG.lambda_1,
                       CFG.lambda_2, CFG.lambda_3, G)


def test_z_keypoints_flying_trot_signs_and_times() -> None:
    H_p, H_to = 0.02, 0.01
    tm = flight_timing(1.5, H_p, H_to, G)
    kp = _kp(tm, H_to)
    z_s = RP.leg_stand_z
    v0, v1, v2, v3, v4 = kp.v
    assert v0 > 0.0   # lambda_0 < 0 times v_td < 0: the foot retracts at touch-down
    assert v1 < 0.0   # -v_to: the foot on the ground extends while the torso rises
    assert v2 > 0.0   # lambda_2 < 0: withdrawal upward
    assert v3 == 0.0 and v4 == v0
    assert kp.p[0] == z_s and kp.p[4] == z_s
    assert kp.p[1] == pytest.approx(z_s - H_to)
    assert kp.p[3] == pytest.approx(z_s + CFG.swing_height)
    a_w = -CFG.lambda_3 * G
    assert kp.p[2] == pytest.approx(kp.p[1] + (v2 * v2 - v1 * v1) / (2 * a_w))
    t = kp.t
    assert all(a < b for a, b in zip(t, t[1:]))
    assert t[1] == pytest.approx(tm.t_stand)
    assert t[4] - t[1] == pytest.approx(tm.t_swing)  # 1/f - t_stand
    t_z1 = t[2] - t[1]
    assert t_z1 == pytest.approx((v2 - v1) / a_w)
    assert t[3] - t[2] == pytest.approx((tm.t_swing - t_z1) * CFG.lambda_1)
    assert t[4] - t[3] == pytest.approx((tm.t_swing - t_z1) * (1 - CFG.lambda_1))


def test_trot_keypoints_have_no_withdrawal() -> None:
    tm = flight_timing(1.5, 0.0, 0.0, G)
    kp = _kp(tm)
    assert kp.t[2] == kp.t[1] and kp.p[2] == kp.p[1] == RP.leg_stand_z
    assert kp.v == (0.0, 0.0, 0.0, 0.0, 0.0)
    assert kp.t[3] - kp.t[1] == pytest.approx(CFG.lambda_1 * tm.t_swing)


@pytest.mark.parametrize("H_to", [0.0, 0.01])
def test_swing_z_is_continuous_and_hits_the_keypoints(H_to: float) -> None:
    tm = flight_timing(1.5, 0.02 if H_to else 0.0, H_to, G)
    kp = _kp(tm, H_to)
    for k in (1, 2, 3, 4):
        ts = kp.t[k] - kp.t[1]
        for e in (-1e-9, 0.0, 1e-9):
            z, zd = swing_z(kp, min(max(ts + e, 0.0), kp.t_swing))
            assert z == pytest.approx(kp.p[k], abs=1e-6)
            assert zd == pytest.approx(kp.v[k], abs=1e-5)
    zs = [kp.swing_z(t)[0] for t in np.linspace(0, kp.t_swing, 2001)]
    assert max(zs) == pytest.approx(RP.leg_stand_z + CFG.swing_height, abs=1e-6)
    assert np.max(np.abs(np.diff(zs))) < 2e-3


def test_withdrawal_lifts_the_foot_in_the_world_during_flight() -> None:
    """Torso ballistic after take-off; foot world height = torso height + z - z_s >= 0."""
    H_p, H_to = 0.02, 0.01
    tm = flight_timing(1.5, H_p, H_to, G)
    kp = _kp(tm, H_to)
    for t in np.linspace(1e-4, min(tm.t_sky, kp.t[2] - kp.t[1]), 50):
        torso = H_to + tm.v_to * t - 0.5 * G * t * t
        foot = torso + kp.swing_z(t)[0] - RP.leg_stand_z
        assert foot > 0.0
    with pytest.raises(ValueError, match="lambda_3"):
        z_keypoints(tm, RP.leg_stand_z, H_to, 0.15, -0.1, 0.6, -1.0, -0.5, G)


# --------------------------------------------------------------------------- eq. 2


def test_raibert_faster_than_commanded_steps_further_forward() -> None:
    T = 0.33
    p_nom, v_l = raibert_foot([1.0, 0.0], [1.0, 0.0], T, 0.08)
    p_fast, _ = raibert_foot([1.0, 0.0], [1.3, 0.0], T, 0.08)
    p_slow, _ = raibert_foot([1.0, 0.0], [0.7, 0.0], T, 0.08)
    assert p_fast[0] > p_nom[0] > p_slow[0]
    assert p_nom[0] == pytest.approx(1.0 * T / 2)  # symmetric stance sweep ...
    assert p_nom[0] + v_l[0] * T == pytest.approx(-p_nom[0])  # ... ends at -v T / 2
    p_left, _ = raibert_foot([0.0, 0.0], [0.0, 0.2], T, 0.08)
    assert p_left[1] > 0.0 and p_left[0] == 0.0


def test_yaw_rate_maps_to_tangential_hip_velocity() -> None:
    wz = 0.5
    for i in range(4):
        r = RP.hip_positions[i, :2]
        v = hip_velocity([0.0, 0.0], wz, r)
        assert v == pytest.approx([-wz * r[1], wz * r[0]])
        assert np.dot(v, r) == pytest.approx(0.0)  # tangential
        assert r[0] * v[1] - r[1] * v[0] > 0.0  # counter-clockwise for wz > 0
    # right legs move forward, left legs backward when turning left
    assert hip_velocity([0, 0], wz, RP.hip_positions[0, :2])[0] > 0.0
    assert hip_velocity([0, 0], wz, RP.hip_positions[1, :2])[0] < 0.0


# --------------------------------------------------------------------------- PlannerCore


def _gait_state(**kw: object) -> GaitFsmOutput:
    tm = flight_timing(1.5, 0.0, 0.0, G)
    base = dict(t=0.0, gait=Gait.TROT, requested=RequestedGait.TROT, step_frequency=1.5,
                clock_rate=1.5, t_stand=tm.t_stand, t_swing=tm.t_swing, t_sky=0.0,
                v_takeoff=0.0, v_touchdown=0.0, cycle_phase=0.2,
                stance=(True, True, True, True), leg_phase=(0.5,) * 4,
                leg_phase_rate=(1 / tm.t_stand,) * 4, gain_ramp=(1.0,) * 4,
                transition_in_progress=False, transition_target=Gait.TROT,
                transition_reason="", cmd_vel=(0.0, 0.0, 0.0))
    base.update(kw)
    return GaitFsmOutput(**base)  # type: ignore[arg-type]


def test_planner_placement_yaw_and_feedback_signs() -> None:
    pl = PlannerCore(RP)
    gs = _gait_state(cmd_vel=(0.0, 0.0, 0.4))
    lt = pl.step(gs, OdomState(ang_vel=(0.0, 0.0, 0.4)))
    pl_ = lt.placement
    assert pl_[0, 1] > RP.stand_foot_positions[0, 1]  # RF (front): +y when turning left
    assert pl_[2, 1] < RP.stand_foot_positions[2, 1]  # RH (hind): -y
    assert pl_[0, 0] > 0.0 and pl_[1, 0] < 0.0        # right legs forward, left back
    assert lt.yaw_rate == 0.4
    slow = pl.step(_gait_state(cmd_vel=(1.0, 0.0, 0.0)), OdomState(lin_vel=(1.0, 0, 0)))
    fast = pl.step(_gait_state(cmd_vel=(1.0, 0.0, 0.0)), OdomState(lin_vel=(1.4, 0, 0)))
    assert np.all(fast.placement[:, 0] > slow.placement[:, 0])
    assert np.all(slow.foot_velocity[:, 0] == pytest.approx(-1.0))  # stance: v^L = -v_d


def test_turn_placement_steps_outward_by_the_pendulum_offset() -> None:
    """Turning left at 2.5 m/s and 0.3 rad/s, every foot lands (H_s / g) v_x w_z further
    right (outward) than without the term; straight running is unchanged by it."""
    def placement(k: float, cmd: tuple[float, float, float]) -> np.ndarray:
        pl = PlannerCore(RP, replace(PlannerConfig(), k_centripetal=k))
        odom = OdomState(lin_vel=(cmd[0], cmd[1], 0.0), ang_vel=(0.0, 0.0, cmd[2]))
        return pl.step(_gait_state(cmd_vel=cmd), odom).placement
    turn = (2.5, 0.0, 0.3)
    shift = placement(1.0, turn) - placement(0.0, turn)
    expect = RP.stand_height / RP.gravity * 2.5 * 0.3
    assert shift[:, 1] == pytest.approx([-expect] * 4)
    assert shift[:, 0] == pytest.approx([0.0] * 4)
    straight = (2.5, 0.0, 0.0)
    assert placement(1.0, straight) == pytest.approx(placement(0.0, straight))


def _run_stack(seconds: float, request: RequestedGait, cmd: tuple[float, float, float],
               fsm: GaitFsm | None = None, pl: PlannerCore | None = None,
               t0: float = 0.0) -> tuple[list, GaitFsm, PlannerCore, float]:
    fsm = fsm or GaitFsm(GaitFsmConfig())
    pl = pl or PlannerCore(RP)
    out, st, t = [], None, t0
    for _ in range(int(round(seconds / DT))):
        t += DT
        odom = OdomState(lin_vel=(st.cmd_vel[0], st.cmd_vel[1], 0.0) if st else (0, 0, 0),
                         ang_vel=(0.0, 0.0, st.cmd_vel[2] if st else 0.0),
                         terrain_inclination=0.0)
        st = fsm.step(t, DT, st.stance if st else None, request, cmd, odom)
        out.append((st, pl.step(st, odom), odom))
    return out, fsm, pl, t


def test_swing_trajectory_lands_on_the_raibert_target_continuously() -> None:
    out, *_ = _run_stack(3.0, RequestedGait.TROT, (0.8, 0.1, 0.2))
    leg = 1
    swings, cur = [], []
    for st, lt, _ in out:
        if lt.swing[leg]:
            cur.append((st, lt))
        elif cur:
            swings.append(cur)
            cur = []
    assert len(swings) >= 3
    for sw in swings[1:]:
        p = np.array([lt.foot_position[leg] for _, lt in sw])
        assert np.max(np.abs(np.diff(p, axis=0))) < 0.01  # continuous per 2 ms tick
        last_st, last = sw[-1]
        assert last_st.leg_phase[leg] > 0.98
        assert p[-1, :2] == pytest.approx(last.placement[leg], abs=5e-3)
        assert p[-1, 2] == pytest.approx(RP.leg_stand_z, abs=2e-3)
        assert p[:, 2].max() == pytest.approx(RP.leg_stand_z + CFG.swing_height, abs=3e-3)
        # x moves forward during the swing (lift-off behind, touch-down ahead)
        assert p[0, 0] < 0.0 < p[-1, 0]


def test_torso_height_targets_trot_and_flying_trot() -> None:
    out, fsm, pl, t = _run_stack(2.0, RequestedGait.TROT, (1.0, 0.0, 0.0))
    assert all(lt.height == RP.stand_height and lt.height_rate == 0.0
               for _, lt, _ in out[-300:])
    out2, *_ = _run_stack(4.0, RequestedGait.FLYING_TROT, (1.5, 0.0, 0.0), fsm, pl, t)
    ft = [(st, lt) for st, lt, _ in out2 if st.gait == Gait.FLYING_TROT]
    assert len(ft) > 500
    h = np.array([lt.height for _, lt, _ in out2])
    hd = np.array([lt.height_rate for _, lt, _ in out2])
    assert np.max(np.abs(np.diff(h))) < 0.003  # continuous, also through the switch
    assert np.max(np.abs(np.diff(hd) / DT)) < 60.0  # no velocity steps (bounded accel)
    H_p, H_to = 0.02, 0.01
    st_ft = [lt for st, lt in ft[200:]]
    peak = max(lt.height for lt in st_ft)
    assert peak == pytest.approx(RP.stand_height + H_p, abs=1e-3)
    for st, lt in ft[200:]:
        if st.flight:  # ballistic: falling at g
            assert lt.height_rate <= ft[0][0].v_takeoff + 1e-9
    tm = flight_timing(1.5, H_p, H_to, G)
    # at a take-off (start of flight) the torso target is H_s + H_to rising at v_to
    takeoffs = [lt for (a, _), (b, lt) in zip(ft, ft[1:]) if not a.flight and b.flight]
    assert takeoffs
    for lt in takeoffs:
        assert lt.height == pytest.approx(RP.stand_height + H_to, abs=2e-3)
        assert lt.height_rate == pytest.approx(tm.v_to, abs=0.03)


def test_planner_works_from_the_message_fields_alone() -> None:
    """Without clock_rate / leg_phase_rate (not in scalf_msgs/GaitState) the planner
    estimates the phase rate and gives the same targets after the first swing tick."""
    out, *_ = _run_stack(3.0, RequestedGait.TROT, (0.8, 0.0, 0.1))
    pl = PlannerCore(RP)
    worst = 0.0
    for k, (st, lt, odom) in enumerate(out):
        bare = replace(st, clock_rate=None, leg_phase_rate=None, transition_target=None)
        lt2 = pl.step(bare, odom)
        assert np.allclose(lt2.foot_position, lt.foot_position, atol=1e-9)
        fresh = [i for i in range(4) if lt.swing[i] and st.leg_phase[i] < 0.02]
        ok = [i for i in range(4) if i not in fresh]
        if k > 0:
            worst = max(worst, float(np.max(np.abs(lt2.foot_velocity[ok]
                                                   - lt.foot_velocity[ok]))))
    assert worst < 1e-6


def test_terrain_pitch_follows_the_virtual_slope() -> None:
    slope = math.radians(20.0)  # uphill ahead
    pl = PlannerCore(RP)
    feet = RP.hip_positions + RP.stand_foot_positions
    # torso level; stance feet on the slope: front feet higher
    feet = feet.copy()
    feet[:, 2] += feet[:, 0] * math.tan(slope)
    gs = _gait_state(stance=(True, False, False, True))  # G2 (RF, LH) in stance
    for k in range(500):
        lt = pl.step(replace(gs, t=k * DT), OdomState(feet_body=feet))
    assert lt.terrain_pitch == pytest.approx(-slope, abs=1e-3)  # REP-103: nose up < 0
    assert lt.pitch == pytest.approx(CFG.k_terrain_pitch * -slope, abs=1e-3)
    # the torso already pitched with the slope: the same feet in the body frame
    feet_b = RP.hip_positions + RP.stand_foot_positions
    odom = OdomState(orientation=rpy_to_quat(0.0, -slope, 0.0), feet_body=feet_b)
    pl2 = PlannerCore(RP)
    for k in range(500):
        lt2 = pl2.step(replace(gs, t=k * DT), odom)
    assert lt2.terrain_pitch == pytest.approx(-slope, abs=1e-3)
    # flat ground: no slope
    pl3 = PlannerCore(RP)
    lt3 = pl3.step(gs, OdomState(feet_body=RP.hip_positions + RP.stand_foot_positions))
    assert lt3.terrain_pitch == pytest.approx(0.0) and lt3.pitch == pytest.approx(0.0)


def test_swing_offset_by_imu_pitch() -> None:
    pl = PlannerCore(RP)
    gs = _gait_state(cmd_vel=(0.5, 0.0, 0.0))
    base = pl.step(gs, OdomState(lin_vel=(0.5, 0, 0))).placement
    nose_up = pl.step(gs, OdomState(lin_vel=(0.5, 0, 0),
                                    orientation=rpy_to_quat(0.0, -0.2, 0.0))).placement
    dx = CFG.k_swing_pitch * abs(RP.leg_stand_z) * math.sin(-0.2)
    assert nose_up[:, 0] - base[:, 0] == pytest.approx([dx] * 4)
    assert dx < 0.0  # nose up (uphill): feet placed back, towards plumb under the hips
    assert nose_up[:, 1] == pytest.approx(base[:, 1])


def test_stand_targets() -> None:
    pl = PlannerCore(RP)
    lt = pl.step(_gait_state(gait=Gait.STAND, stance=(True,) * 4), None)
    assert lt.swing == (False,) * 4
    assert lt.height == RP.stand_height and lt.height_rate == 0.0
    assert np.allclose(lt.foot_position, RP.stand_foot_positions)


# --------------------------------------------------------------------------- config


def test_planner_yaml_has_every_parameter_and_matches_defaults() -> None:
    params = yaml.safe_load(default_config_path().read_text())["/**"]["ros__parameters"]
    assert set(params) == {f.name for f in fields(PlannerConfig)}
    assert load_planner_config() == PlannerConfig()
    with pytest.raises(ValueError, match="unknown"):
        PlannerConfig.from_mapping({"k_xvv": 1.0})
    with pytest.raises(ValueError, match="lambda_3"):
        PlannerConfig.from_mapping({"lambda_3": -0.9})
