"""Unit tests of scalf_estimator.estimator_core on synthetic, geometrically consistent data.

The generator takes a known torso trajectory (position, velocity, acceleration, attitude,
body rate) and known world foot positions/velocities, and produces what the robot would
measure: the IMU quaternion, gyro and specific force, and joint angles/rates from the leg IK
(checked against the FK) so that the kinematics seen by the filter are exact up to the
added sensor noise.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scalf_description.kinematics import LegKinematics
from scalf_description.params import load_robot_params
from scalf_estimator.estimator_core import (
    FAULT_CONTACT,
    FAULT_IMU_DROPOUT,
    FAULT_SLIP,
    EstimatorConfig,
    EstimatorCore,
    load_estimator_config,
    quat_to_matrix,
)

DT = 0.002  # 500 Hz
PARAMS = load_robot_params()
KIN = LegKinematics(PARAMS)
G = np.array([0.0, 0.0, -PARAMS.gravity])
R_FOOT = PARAMS.foot_radius
ALL = np.ones(4, dtype=bool)
NONE = np.zeros(4, dtype=bool)
G1 = np.array([False, True, True, False])  # LF, RH


@dataclass
class Truth:
    """Torso and feet at one instant (world frame)."""

    p: np.ndarray
    v: np.ndarray
    a: np.ndarray
    rot: Rotation
    w_body: np.ndarray
    feet: np.ndarray  # (4, 3)
    feet_v: np.ndarray  # (4, 3)


class Synth:
    """Turns a Truth into sensor readings, with seeded Gaussian noise."""

    def __init__(self, seed: int = 0, noise: bool = True,
                 imu_offset: np.ndarray | None = None) -> None:
        self.rng = np.random.default_rng(seed)
        self.noise = 1.0 if noise else 0.0
        self.imu_offset = np.zeros(3) if imu_offset is None else np.asarray(imu_offset)

    def _n(self, sigma: float, n: int) -> np.ndarray:
        return self.noise * sigma * self.rng.standard_normal(n)

    def sense(self, tr: Truth) -> dict:
        """IMU and joint readings for the truth state."""
        r_mat = tr.rot.as_matrix()
        x, y, z, w = tr.rot.as_quat()
        q12 = np.zeros(12)
        qd12 = np.zeros(12)
        for i in range(4):
            p_b = r_mat.T @ (tr.feet[i] - tr.p)
            p_leg = p_b - KIN.hip_positions[i]
            q3 = KIN.ik(i, p_leg)
            assert np.allclose(KIN.fk(i, q3), p_leg, atol=1e-9), "IK/FK mismatch"
            pd_b = -np.cross(tr.w_body, p_b) + r_mat.T @ (tr.feet_v[i] - tr.v)
            q12[3 * i:3 * i + 3] = q3
            qd12[3 * i:3 * i + 3] = np.linalg.solve(KIN.jacobian(i, q3), pd_b)
        # specific force at the IMU point (constant body rate: no tangential term)
        f = r_mat.T @ (tr.a - G) + np.cross(tr.w_body, np.cross(tr.w_body, self.imu_offset))
        return dict(
            imu_quat_wxyz=np.array([w, x, y, z]),
            gyro=tr.w_body + self._n(0.005, 3),
            accel=f + self._n(0.05, 3),
            joint_q12=q12 + self._n(2e-4, 12),
            joint_qd12=qd12 + self._n(0.01, 12),
        )


def stand_feet(p: np.ndarray, rot: Rotation, dz_leg: float = 0.0) -> np.ndarray:
    """World foot positions of the stand pose (leg frame (0, +-L0, L_s + dz_leg))."""
    leg = np.array(PARAMS.stand_foot_positions)
    leg[:, 2] += dz_leg
    return p + rot.apply(KIN.hip_positions + leg)


def yaw_rot(yaw: float) -> Rotation:
    return Rotation.from_euler("z", yaw)


def run(est: EstimatorCore, syn: Synth, truths, contacts, t0: float = 0.0, mutate=None):
    """Feed a list of Truth with per-step contact flags; return the outputs."""
    outs = []
    for k, (tr, c) in enumerate(zip(truths, contacts)):
        meas = syn.sense(tr)
        if mutate is not None:
            mutate(k, meas)
        outs.append(est.update(t0 + k * DT, DT, contact_flags4=c, **meas))
    return outs


def moving_stance(v: np.ndarray, n: int, yaw_rate: float = 0.0, p0=None,
                  feet: np.ndarray | None = None, t_offset: float = 0.0):
    """Torso at constant linear velocity (and yaw rate) over feet fixed in the world."""
    p0 = np.array([0.0, 0.0, PARAMS.stand_height]) if p0 is None else np.asarray(p0)
    # put the feet so that the stance is centred in time
    mid = p0 + v * (n * DT / 2)
    if feet is None:
        feet = stand_feet(mid, yaw_rot(yaw_rate * n * DT / 2))
    out = []
    for k in range(n):
        t = k * DT + t_offset
        rot = yaw_rot(yaw_rate * t)
        out.append(Truth(p0 + v * t, v.copy(), np.zeros(3), rot,
                         np.array([0.0, 0.0, yaw_rate]), feet.copy(), np.zeros((4, 3))))
    return out


def test_config_file_matches_dataclass() -> None:
    """The shipped params file sets every parameter, and to the dataclass defaults."""
    cfg = load_estimator_config()
    assert cfg == EstimatorConfig()
    import yaml

    from scalf_estimator.estimator_core import default_config_path

    with open(default_config_path(), encoding="utf-8") as f:
        params = yaml.safe_load(f)["/**"]["ros__parameters"]
    assert set(params) == {f.name for f in EstimatorConfig.__dataclass_fields__.values()}
    # ROS 2 parameters are typed by the dataclass defaults: 1 is not 1.0, a list stays
    defaults = EstimatorConfig()
    for name, value in params.items():
        want = type(getattr(defaults, name))
        want = list if want is tuple else want
        assert type(value) is want, f"{name}: {type(value).__name__} in the yaml"
    with pytest.raises(ValueError):
        EstimatorConfig.from_dict({"not_a_parameter": 1.0})


def test_not_ready_until_two_feet_touch() -> None:
    """Start-up waits for >= 2 stance feet, then puts the ground at z = 0."""
    est = EstimatorCore(PARAMS)
    syn = Synth(noise=False)
    p = np.array([0.0, 0.0, PARAMS.stand_height])
    tr = Truth(p, np.zeros(3), np.zeros(3), yaw_rot(0.0), np.zeros(3),
               stand_feet(p, yaw_rot(0.0)), np.zeros((4, 3)))
    for k, c in enumerate([NONE, np.array([1, 0, 0, 0], bool)]):
        out = est.update(k * DT, DT, contact_flags4=c, **syn.sense(tr))
        assert not out.ready
    out = est.update(2 * DT, DT, contact_flags4=G1, **syn.sense(tr))
    assert out.ready
    assert out.position[2] == pytest.approx(PARAMS.stand_height, abs=1e-6)
    assert out.height_above_ground == pytest.approx(PARAMS.stand_height, abs=1e-6)


def test_stance_velocity_converges_and_position_does_not_drift() -> None:
    """4-foot stance, body at constant velocity and yaw rate: v from 0 to truth in ms."""
    v = np.array([0.8, 0.2, 0.0])
    truths = moving_stance(v, 300, yaw_rate=0.3)
    est = EstimatorCore(PARAMS)
    outs = run(est, Synth(seed=1), truths, [ALL] * len(truths))
    err = np.array([np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)])
    assert err[0] > 0.3  # the filter starts at rest, so there is something to converge
    assert err[20:].max() < 0.05  # within 40 ms
    assert err[50:].max() < 0.02  # within 100 ms
    disp_est = outs[-1].position - outs[0].position
    disp_true = truths[-1].p - truths[0].p
    assert np.linalg.norm(disp_est - disp_true) < 0.005  # 0.5 m travelled in 0.6 s
    assert abs(outs[-1].position[2] - truths[-1].p[2]) < 0.005
    vb_true = truths[-1].rot.inv().apply(v)
    assert np.allclose(outs[-1].velocity_body, vb_true, atol=0.02)
    assert all(o.stance.all() and not o.slipping.any() and o.faults == 0 for o in outs)


def _stance_then_flight(n_stance: int, n_flight: int, v0: np.ndarray,
                        w_body: np.ndarray = np.array([0.0, 0.4, 0.2])):
    """Diagonal (G1) stance at v0, then a ballistic flight with the legs held in the body
    while the torso turns at the constant body rate ``w_body``."""
    stance = moving_stance(v0, n_stance)
    last = stance[-1]
    p_to = last.p + v0 * DT
    rot = last.rot
    flight = []
    for k in range(n_flight):
        t = k * DT
        p = p_to + v0 * t + 0.5 * G * t * t
        v = v0 + G * t
        r_k = rot * Rotation.from_rotvec(w_body * t)
        r_mat = r_k.as_matrix()
        p_b = KIN.hip_positions + PARAMS.stand_foot_positions + np.array([0.0, 0.0, 0.1])
        feet = p + p_b @ r_mat.T
        w_world = r_mat @ w_body
        feet_v = v + np.cross(w_world, p_b @ r_mat.T)
        flight.append(Truth(p, v, G.copy(), r_k, w_body, feet, feet_v))
    contacts = [G1] * n_stance + [NONE] * n_flight
    return stance + flight, contacts


def test_flight_follows_ballistic_truth() -> None:
    """No stance foot and a zero accelerometer reading (free fall): v and p stay ballistic."""
    v0 = np.array([1.5, 0.1, 0.6])
    truths, contacts = _stance_then_flight(150, 125, v0)  # 0.3 s stance, 0.25 s flight
    est = EstimatorCore(PARAMS)
    outs = run(est, Synth(seed=2), truths, contacts)
    k_to = 150
    assert all(not o.stance.any() for o in outs[k_to:])
    assert all(o.ready and o.faults == 0 for o in outs)
    pos_err_to = outs[k_to - 1].position - truths[k_to - 1].p
    for o, tr in zip(outs[k_to:], truths[k_to:]):
        assert np.linalg.norm(o.velocity_world - tr.v) < 0.03
        assert np.linalg.norm(o.position - tr.p - pos_err_to) < 0.01
    # the vertical velocity really changed by g T (the paper's estimator would freeze it)
    dvz = outs[-1].velocity_world[2] - outs[k_to].velocity_world[2]
    assert dvz == pytest.approx(-PARAMS.gravity * (len(truths) - 1 - k_to) * DT, abs=0.03)
    q_true = truths[-1].rot.as_quat()
    assert abs(np.dot(outs[-1].quat_wxyz, [q_true[3], *q_true[:3]])) > 1 - 1e-6


def test_imu_lever_arm_is_compensated() -> None:
    """IMU 0.4 m ahead of B, torso spinning at 3 rad/s in flight: the centripetal
    acceleration at the IMU (3.6 m/s^2) is removed when imu_position_body is set."""
    v0 = np.array([1.0, 0.0, 0.5])
    offset = np.array([0.4, 0.0, 0.0])
    truths, contacts = _stance_then_flight(150, 125, v0, w_body=np.array([0.0, 0.0, 3.0]))
    errs = {}
    for name, cfg in (("set", EstimatorConfig(imu_position_body=tuple(offset))),
                      ("unset", EstimatorConfig())):
        outs = run(EstimatorCore(PARAMS, cfg), Synth(seed=16, imu_offset=offset), truths,
                   contacts)
        errs[name] = np.linalg.norm(outs[-1].velocity_world - truths[-1].v)
    assert errs["set"] < 0.03
    assert errs["unset"] > 0.3


def test_touchdown_after_flight_is_not_a_slip() -> None:
    """Landing kills the vertical velocity in one tick: all feet disagree with the IMU
    prediction, which is then the thing that is wrong, so no foot is flagged and v follows
    the legs within a few tens of ms."""
    v0 = np.array([1.5, 0.0, 0.6])
    n_st, n_fl, n_land = 150, 100, 100
    truths, contacts = _stance_then_flight(n_st, n_fl, v0)
    last = truths[-1]
    v_land = np.array([last.v[0], last.v[1], 0.0])
    p_land = last.p + last.v * DT
    feet = stand_feet(p_land + v_land * (n_land * DT / 2), last.rot)
    for k in range(n_land):
        p = p_land + v_land * k * DT
        truths.append(Truth(p, v_land.copy(), np.zeros(3), last.rot, np.zeros(3),
                            feet.copy(), np.zeros((4, 3))))
    contacts += [~G1] * n_land
    outs = run(EstimatorCore(PARAMS), Synth(seed=13), truths, contacts)
    k_td = n_st + n_fl
    assert np.linalg.norm(outs[k_td - 1].velocity_world - last.v) < 0.03
    assert not any(o.slipping.any() for o in outs)
    err = [np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)]
    assert err[k_td] > 0.3  # the jump is real
    assert max(err[k_td + 25:]) < 0.05  # 50 ms after touch-down


def _slip_scenario(slip_detection: bool, onset: float = 0.0):
    """G1 stance at 0.5 m/s; from 0.2 s the RH foot slides forward at 0.5 m/s for 0.2 s
    (reaching that speed linearly over ``onset`` seconds)."""
    v = np.array([0.5, 0.0, 0.0])
    n0, n_slip, n_after = 100, 100, 50
    truths = moving_stance(v, n0 + n_slip + n_after)
    v_slip = np.array([0.5, 0.0, 0.0])
    s = np.zeros(3)
    for k, tr in enumerate(truths):
        if n0 <= k < n0 + n_slip:
            tr.feet_v[2] = v_slip * (min(1.0, (k - n0) * DT / onset) if onset > 0 else 1.0)
        s = s + tr.feet_v[2] * DT
        tr.feet[2] = tr.feet[2] + s - tr.feet_v[2] * DT  # position at the start of the step
    cfg = EstimatorConfig(slip_detection=slip_detection)
    est = EstimatorCore(PARAMS, cfg)
    outs = run(est, Synth(seed=3), truths, [G1] * len(truths))
    err = np.array([np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)])
    return outs, err, (n0, n0 + n_slip)


def test_slipping_foot_is_flagged_and_rejected() -> None:
    """The sliding foot is flagged at once; the velocity stays within 5 cm/s of the truth."""
    outs, err, (k0, k1) = _slip_scenario(slip_detection=True)
    flags = np.array([o.slipping for o in outs])
    assert not flags[:k0].any()
    assert flags[k0:k1, 2].all()
    assert not flags[:, 1].any()  # the other stance foot is never blamed
    assert not flags[k1 + 15:].any()  # cleared once the foot holds again (30 ms)
    assert all(outs[k].faults & FAULT_SLIP for k in range(k0, k1))
    assert not outs[k0 + 10].stance[2] and outs[k0 + 10].stance[1]
    assert err[50:].max() < 0.05


def test_gradual_slip_is_blamed_on_the_right_foot() -> None:
    """A slide that builds up over 20 ms drags the torso estimate before the gate trips;
    comparing the feet with each other (not with the dragged estimate) still catches it."""
    outs, err, (k0, k1) = _slip_scenario(slip_detection=True, onset=0.02)
    flags = np.array([o.slipping for o in outs])
    assert flags[k0 + 15:k1, 2].all() and not flags[:, [0, 1, 3]].any()
    assert err[50:].max() < 0.08
    _, err_off, _ = _slip_scenario(slip_detection=False, onset=0.02)
    assert err_off[k0:k1].max() > 0.2


def test_slip_detection_matters() -> None:
    """Without the slip gate the same slide drags the velocity estimate well off."""
    outs, err, (k0, k1) = _slip_scenario(slip_detection=False)
    assert not any(o.slipping.any() for o in outs)
    assert err[k0:k1].max() > 0.15


def test_imu_dropout_is_bridged_then_flagged() -> None:
    """NaN / stale IMU samples are rejected; short gaps are bridged, long ones flagged."""
    v = np.array([0.6, 0.0, 0.0])
    n = 300
    truths = moving_stance(v, n, yaw_rate=0.5)
    short = range(100, 110)  # 20 ms of NaN
    long_ = range(160, 260)  # 200 ms of NaN
    stale = 280  # one sample repeated (stamp not newer)

    def mutate(k: int, meas: dict) -> None:
        if k in short:
            meas["accel"] = np.full(3, np.nan)
        if k in long_:
            meas["imu_quat_wxyz"] = np.array([np.nan, 0.0, 0.0, 0.0])
        meas["imu_stamp"] = (k - 1 if k == stale else k) * DT

    est = EstimatorCore(PARAMS)
    outs = run(est, Synth(seed=4), truths, [ALL] * n, mutate=mutate)
    drop = np.array([o.imu_dropout for o in outs])
    fault = np.array([o.imu_fault for o in outs])
    expect = np.zeros(n, dtype=bool)
    expect[list(short) + list(long_) + [stale]] = True
    assert (drop == expect).all()
    assert not fault[short].any()
    assert not fault[160:184].any() and fault[186:260].all()  # > 50 ms of hold
    assert not fault[260:].any()
    assert all(outs[k].faults & FAULT_IMU_DROPOUT for k in np.flatnonzero(expect))
    err = np.array([np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)])
    assert err[50:].max() < 0.05  # the legs keep the velocity even without IMU
    # the orientation was integrated with the last rate through the short gap
    q = truths[109].rot.as_quat()
    assert abs(np.dot(outs[109].quat_wxyz, [q[3], *q[:3]])) > math.cos(math.radians(0.25))
    assert all(np.isfinite(o.position).all() for o in outs)


def test_imu_none_and_bad_quaternion_rejected() -> None:
    """A missing sample (None) and a non-unit quaternion are dropouts too."""
    truths = moving_stance(np.zeros(3), 30)

    def mutate(k: int, meas: dict) -> None:
        if k == 10:
            meas["gyro"] = None
        if k == 20:
            meas["imu_quat_wxyz"] = 2.0 * meas["imu_quat_wxyz"]

    outs = run(EstimatorCore(PARAMS), Synth(seed=5), truths, [ALL] * 30, mutate=mutate)
    assert [k for k, o in enumerate(outs) if o.imu_dropout] == [10, 20]


def test_nan_joints_skip_the_correction() -> None:
    """Non-finite joint data: predict only, flag joint_fault, no NaN in the state."""
    v = np.array([0.5, 0.0, 0.0])
    truths = moving_stance(v, 150)

    def mutate(k: int, meas: dict) -> None:
        if 80 <= k < 90:
            meas["joint_qd12"][4] = np.nan
        if k == 95:
            meas["joint_q12"] = None

    outs = run(EstimatorCore(PARAMS), Synth(seed=14), truths, [ALL] * 150, mutate=mutate)
    assert [k for k, o in enumerate(outs) if o.joint_fault] == [*range(80, 90), 95]
    assert all(np.isfinite(o.position).all() and np.isfinite(o.velocity_world).all()
               for o in outs)
    err = [np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)]
    assert max(err[50:]) < 0.05


def test_contact_claimed_by_a_lifted_foot_is_a_fault() -> None:
    """RF keeps reporting contact while its foot rises 0.2 m and stays there."""
    truths = moving_stance(np.zeros(3), 250)
    for k, tr in enumerate(truths):
        lift = min(max(k - 100, 0), 50) / 50 * 0.2
        tr.feet[0] = tr.feet[0] + [0.0, 0.0, lift]
        if 100 <= k < 150:
            tr.feet_v[0] = [0.0, 0.0, 0.2 / (50 * DT)]
    outs = run(EstimatorCore(PARAMS), Synth(seed=15), truths, [ALL] * 250)
    assert not any(o.contact_fault.any() for o in outs[:100])
    assert any(o.slipping[0] for o in outs[100:150])  # a moving "stance" foot
    assert all(o.contact_fault[0] and o.faults & FAULT_CONTACT for o in outs[150:])
    assert not any(o.contact_fault[1:].any() for o in outs)
    # the lifted foot is not taken for terrain: the plane stays level, the height right
    assert all(abs(o.terrain_pitch) < math.radians(1.0) for o in outs)
    assert outs[-1].height_above_ground == pytest.approx(PARAMS.stand_height, abs=0.01)


@pytest.mark.parametrize("yaw, pitch, roll", [(0.0, -20.0, 0.0), (90.0, 0.0, -20.0)])
def test_terrain_pitch_on_20_deg_slope(yaw: float, pitch: float, roll: float) -> None:
    """Stance on a 20 deg slope rising along world +x: the virtual slope within 1 deg.

    Body aligned with the slope (nose up when facing uphill). Facing uphill gives a
    negative pitch (REP-103), facing along the contour line a negative roll.
    """
    alpha = math.radians(20.0)
    if yaw == 0.0:
        rot = Rotation.from_euler("y", -alpha)
    else:
        rot = Rotation.from_euler("z", math.radians(yaw)) * Rotation.from_euler("x", -alpha)
    normal = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
    assert np.allclose(rot.apply([0.0, 0.0, 1.0]), normal)
    p = normal * PARAMS.stand_height
    feet = stand_feet(p, rot)
    # foot centres at foot_radius from the surface z = x tan(alpha)
    assert np.allclose((feet - [0, 0, 0]) @ normal, R_FOOT)
    truths = [Truth(p, np.zeros(3), np.zeros(3), rot, np.zeros(3), feet, np.zeros((4, 3)))
              for _ in range(300)]
    # first 0.2 s on all feet, then a trot: diagonal pairs alternate every 0.1 s
    contacts = [ALL] * 100 + [G1 if (k // 50) % 2 == 0 else ~G1 for k in range(200)]
    outs = run(EstimatorCore(PARAMS), Synth(seed=6), truths, contacts)
    assert math.degrees(outs[0].terrain_pitch) == pytest.approx(pitch, abs=1.0)
    for o in outs[100:]:
        assert math.degrees(o.terrain_pitch) == pytest.approx(pitch, abs=1.0)
        assert math.degrees(o.terrain_roll) == pytest.approx(roll, abs=1.0)
        assert o.height_above_ground == pytest.approx(
            PARAMS.stand_height / math.cos(alpha), abs=0.01)


def test_terrain_pitch_from_two_diagonal_feet_only() -> None:
    """Started on one diagonal pair on the slope: the pitch of the front-hind line."""
    alpha = math.radians(20.0)
    rot = Rotation.from_euler("y", -alpha)
    normal = rot.apply([0.0, 0.0, 1.0])
    p = normal * PARAMS.stand_height
    feet = stand_feet(p, rot)
    truths = [Truth(p, np.zeros(3), np.zeros(3), rot, np.zeros(3), feet, np.zeros((4, 3)))
              for _ in range(200)]
    outs = run(EstimatorCore(PARAMS), Synth(seed=7), truths, [G1] * 200)
    assert math.degrees(outs[-1].terrain_pitch) == pytest.approx(-20.0, abs=1.0)


def test_terrain_pitch_is_low_pass_filtered() -> None:
    """A step in the footholds' slope shows in the pitch with the configured lag."""
    alpha = math.radians(20.0)
    rot_flat = Rotation.identity()
    p = np.array([0.0, 0.0, PARAMS.stand_height])
    flat = stand_feet(p, rot_flat)
    # same torso, but the front feet now stand 0.4 m higher: the hind feet keep theirs
    high = flat.copy()
    dz = math.tan(alpha) * (KIN.hip_positions[0, 0] - KIN.hip_positions[2, 0])
    high[[0, 1], 2] += dz
    truths = [Truth(p, np.zeros(3), np.zeros(3), rot_flat, np.zeros(3), flat, np.zeros((4, 3)))
              for _ in range(50)]
    truths += [Truth(p, np.zeros(3), np.zeros(3), rot_flat, np.zeros(3), high,
                     np.zeros((4, 3))) for _ in range(250)]
    # the front feet lift (swing) while moving up, then touch down again
    contacts = [ALL] * 45 + [np.array([0, 0, 1, 1], bool)] * 10 + [ALL] * 245
    outs = run(EstimatorCore(PARAMS), Synth(seed=8, noise=False), truths, contacts)
    pitch = np.degrees([o.terrain_pitch for o in outs])
    assert abs(pitch[44]) < 0.1
    tau = EstimatorConfig().terrain_time_constant
    k_half = 55 + int(0.5 * tau / DT)
    assert -19.0 < pitch[k_half] < -1.0  # still on the way
    assert pitch[-1] == pytest.approx(-20.0, abs=0.5)


def test_contact_trust_input_deweights_a_leg() -> None:
    """A leg flagged in contact with trust 0 is not used; default trust ramps in."""
    truths = moving_stance(np.array([0.3, 0.0, 0.0]), 40)
    est = EstimatorCore(PARAMS)
    syn = Synth(seed=9)
    trust = np.array([1.0, 1.0, 1.0, 0.0])
    outs = [est.update(k * DT, DT, contact_flags4=ALL, contact_trust4=trust,
                       **syn.sense(tr)) for k, tr in enumerate(truths)]
    assert (outs[-1].stance == [True, True, True, False]).all()
    assert outs[1].trust[0] < outs[-1].trust[0] == pytest.approx(1.0)


def test_reset_forgets_state() -> None:
    """After reset() the filter waits for contact again and starts at the new origin."""
    truths = moving_stance(np.array([0.5, 0.0, 0.0]), 50)
    est = EstimatorCore(PARAMS)
    run(est, Synth(seed=10), truths, [ALL] * 50)
    est.reset(initial_xy=(2.0, -1.0))
    syn = Synth(seed=11)
    out = est.update(1.0, DT, contact_flags4=NONE, **syn.sense(truths[0]))
    assert not out.ready
    out = est.update(1.002, DT, contact_flags4=ALL, **syn.sense(truths[0]))
    assert out.ready and np.allclose(out.position[:2], [2.0, -1.0], atol=1e-3)


def test_quat_to_matrix_matches_scipy() -> None:
    """The hot-path quaternion conversion agrees with scipy (w, x, y, z order)."""
    r = Rotation.from_euler("zyx", [0.7, -0.3, 0.2])
    x, y, z, w = r.as_quat()
    assert np.allclose(quat_to_matrix(np.array([w, x, y, z])), r.as_matrix(), atol=1e-12)


def test_update_time_budget() -> None:
    """One update stays far below the 2 ms control period (median of 2000)."""
    truths = moving_stance(np.array([0.5, 0.0, 0.0]), 100)
    syn = Synth(seed=12)
    meas = [syn.sense(tr) for tr in truths]
    est = EstimatorCore(PARAMS)
    times = []
    for k in range(2000):
        m = meas[k % 100]
        c = ALL if (k // 50) % 3 == 0 else (G1 if (k // 50) % 3 == 1 else ~G1)
        t0 = time.perf_counter()
        est.update(k * DT, DT, contact_flags4=c, **m)
        times.append(time.perf_counter() - t0)
    assert np.median(times) < 1e-3
