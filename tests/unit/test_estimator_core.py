"""Unit tests of scalf_estimator.estimator_core on synthetic, geometrically consistent data.

The generator takes a known torso trajectory (position, velocity, acceleration, attitude,
body rate) and known world foot positions/velocities, and produces what the robot would
measure: the IMU quaternion, gyro and specific force, and joint angles/rates from the leg IK
(checked against the FK) so that the kinematics seen by the filter are exact up to the
added sensor noise.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from scalf_description.kinematics import LegKinematics
from scalf_description.params import load_robot_params
from scalf_estimator.attitude import quat_to_matrix
from scalf_estimator.estimator_config import EstimatorConfig, load_estimator_config
from scalf_estimator.estimator_core import EstimatorCore
from scalf_estimator.estimator_types import FAULT_CONTACT, FAULT_IMU_DROPOUT, FAULT_SLIP

DT = 0.002  # 500 Hz
PARAMS = load_robot_params()
KIN = LegKinematics(PARAMS)
G = np.array([0.0, 0.0, -PARAMS.gravity])
R_FOOT = PARAMS.foot_radius
ALL = np.ones(4, dtype=bool)
NONE = np.zeros(4, dtype=bool)
G1 = np.array([False, True, True, False])  # LF, RH


def core(**overrides) -> EstimatorCore:
    """A filter with the default parameters except ``overrides``, for point feet.

    The generator's feet are points: a stance foot centre stays put however its shank turns.
    The estimator's default foot model is a rolling sphere (``foot_rolling``), whose centre
    moves as the shank turns; the tests on synthetic data switch it off, except the ones
    that generate rolling feet.
    """
    return EstimatorCore(PARAMS, EstimatorConfig(**{"foot_rolling": False, **overrides}))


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
    """The shipped params file sets every parameter, and to the dataclass defaults; beside
    them only the node's own (EstimatorNodeParams)."""
    cfg = load_estimator_config()
    assert cfg == EstimatorConfig()
    import dataclasses

    import yaml

    from scalf_estimator.estimator_config import EstimatorNodeParams, default_config_path

    with open(default_config_path(), encoding="utf-8") as f:
        params = yaml.safe_load(f)["/**"]["ros__parameters"]
    own = {f.name for f in dataclasses.fields(EstimatorNodeParams)}
    assert set(params) - own == {f.name for f in dataclasses.fields(EstimatorConfig)}
    assert own <= set(params)
    # ROS 2 parameters are typed by the dataclass defaults: 1 is not 1.0, a list stays
    defaults = EstimatorConfig()
    for name, value in params.items():
        if name in own:
            continue
        want = type(getattr(defaults, name))
        want = list if want is tuple else want
        assert type(value) is want, f"{name}: {type(value).__name__} in the yaml"
    with pytest.raises(ValueError):
        EstimatorConfig.from_dict({"not_a_parameter": 1.0})


def test_not_ready_until_two_feet_touch() -> None:
    """Start-up waits for >= 2 stance feet, then puts the ground at z = 0."""
    est = core()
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
    est = core()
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
    assert not any(o.imu_leg_mismatch for o in outs)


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
    est = core()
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


def test_lost_samples_in_flight_are_integrated_over_their_real_length() -> None:
    """60 ms of samples lost in a flight (a loaded machine dropping messages): the next
    update's dt spans the gap and the ballistic prediction over it stays right."""
    v0 = np.array([1.5, 0.1, 0.6])
    truths, contacts = _stance_then_flight(150, 125, v0)
    syn = Synth(seed=26)
    est = core()
    gap = range(200, 230)
    t_last, outs = None, {}
    for k, (tr, c) in enumerate(zip(truths, contacts)):
        meas = syn.sense(tr)
        if k in gap:
            continue
        t = k * DT
        outs[k] = est.update(t, DT if t_last is None else t - t_last, contact_flags4=c,
                             **meas)
        t_last = t
    k_to = 149
    pos_err_to = outs[k_to].position - truths[k_to].p
    after = outs[gap.stop]
    assert np.linalg.norm(after.velocity_world - truths[gap.stop].v) < 0.03
    assert np.linalg.norm(after.position - truths[gap.stop].p - pos_err_to) < 0.01


def test_imu_lever_arm_is_compensated() -> None:
    """IMU 0.4 m ahead of B, torso spinning at 3 rad/s in flight: the centripetal
    acceleration at the IMU (3.6 m/s^2) is removed when imu_position_body is set."""
    v0 = np.array([1.0, 0.0, 0.5])
    offset = np.array([0.4, 0.0, 0.0])
    truths, contacts = _stance_then_flight(150, 125, v0, w_body=np.array([0.0, 0.0, 3.0]))
    errs = {}
    for name, est in (("set", core(imu_position_body=tuple(offset))), ("unset", core())):
        outs = run(est, Synth(seed=16, imu_offset=offset), truths, contacts)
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
    outs = run(core(), Synth(seed=13), truths, contacts)
    k_td = n_st + n_fl
    assert np.linalg.norm(outs[k_td - 1].velocity_world - last.v) < 0.03
    assert not any(o.slipping.any() for o in outs)
    err = [np.linalg.norm(o.velocity_world - tr.v) for o, tr in zip(outs, truths)]
    assert err[k_td] > 0.3  # the jump is real
    assert max(err[k_td + 25:]) < 0.05  # 50 ms after touch-down
    # the legs took over because they disagreed with the IMU by more than a foot can sink
    assert not any(o.imu_leg_mismatch for o in outs[:k_td])
    assert any(o.imu_leg_mismatch for o in outs[k_td:k_td + 25])


# ---------------------------------------------------------------- attitude, ground, feet
def _wxyz(rot: Rotation) -> np.ndarray:
    x, y, z, w = rot.as_quat()
    return np.array([w, x, y, z])


def _att_err(out, tr: Truth) -> np.ndarray:
    """Orientation error of an output as a world rotation vector [rad]."""
    w, x, y, z = out.quat_wxyz
    return (Rotation.from_quat([x, y, z, w]) * tr.rot.inv()).as_rotvec()


def test_attitude_filter_averages_the_quaternion_noise() -> None:
    """IMU quaternion with 2 mrad white noise per axis: fused with the gyro, the tilt error
    is a small fraction of the measurement's, and yaw follows the turning torso."""
    n = 600
    truths = moving_stance(np.array([0.3, 0.0, 0.0]), n, yaw_rate=0.5)
    rms = {}
    for tau in (0.2, 0.0):
        rng = np.random.default_rng(21)

        def mutate(k: int, meas: dict) -> None:
            w, x, y, z = meas["imu_quat_wxyz"]
            noisy = (Rotation.from_quat([x, y, z, w])
                     * Rotation.from_rotvec(0.002 * rng.standard_normal(3)))
            meas["imu_quat_wxyz"] = _wxyz(noisy)

        outs = run(core(attitude_time_constant=tau), Synth(seed=17), truths, [ALL] * n,
                   mutate=mutate)
        err = np.array([_att_err(o, tr) for o, tr in zip(outs, truths)])[100:]
        rms[tau] = math.sqrt(float(np.mean(np.sum(err[:, :2] ** 2, axis=1))))
        if tau > 0.0:
            assert np.abs(err[:, :2]).max() < 1.0e-3
            assert np.abs(err[:, 2]).max() < 1.5e-3  # yaw: no lag behind the 0.5 rad/s turn
    assert rms[0.0] == pytest.approx(0.002 * math.sqrt(2.0), rel=0.15)  # raw IMU
    assert rms[0.2] < 0.2 * rms[0.0]


def test_attitude_rejects_a_far_off_imu_quaternion_unless_it_lasts() -> None:
    """An IMU quaternion more than ``attitude_reset_angle`` off the estimate is an outlier:
    the gyro carries the estimate. Only one that stays off for ``attitude_reset_time`` (an
    IMU that re-aligned) is taken as it is."""
    n_ticks = 30 + int(round(0.2 / DT)) + 20
    truths = moving_stance(np.zeros(3), n_ticks)
    jump = Rotation.from_rotvec([0.0, 0.0, 0.5])

    def spike(k: int, meas: dict) -> None:
        if 30 <= k < 35 or 40 <= k < 45:
            w, x, y, z = meas["imu_quat_wxyz"]
            meas["imu_quat_wxyz"] = _wxyz(jump * Rotation.from_quat([x, y, z, w]))

    def persistent(k: int, meas: dict) -> None:
        if k >= 30:
            w, x, y, z = meas["imu_quat_wxyz"]
            meas["imu_quat_wxyz"] = _wxyz(jump * Rotation.from_quat([x, y, z, w]))

    c = core()
    outs = run(c, Synth(seed=18), truths, [ALL] * n_ticks, mutate=spike)
    assert max(abs(_att_err(o, tr)[2]) for o, tr in zip(outs, truths)) < 1e-3
    assert c.attitude_outliers == 10
    outs = run(core(), Synth(seed=18), truths, [ALL] * n_ticks, mutate=persistent)
    k_reset = 30 + int(round(0.2 / DT))
    assert abs(_att_err(outs[k_reset - 2], truths[k_reset - 2])[2]) < 1e-3
    assert _att_err(outs[-1], truths[-1])[2] == pytest.approx(0.5, abs=1e-3)


def test_start_up_after_a_drop_takes_the_velocity_of_the_fall() -> None:
    """The robot falls from rest onto its feet: at the first contact the legs still move
    with the torso and cannot tell its velocity, the IMU integrated since it started can
    (less the leak of ``startup_velocity_time_constant``: t / (2 tau) of it, 6 % here)."""
    p0 = np.array([0.0, 0.0, PARAMS.stand_height + 0.02])
    n_fall = 32  # 64 ms of free fall: 2 cm
    truths = []
    for k in range(n_fall + 1):
        t = k * DT
        p = p0 + 0.5 * G * t * t
        v = G * t
        truths.append(Truth(p, v, G.copy(), Rotation.identity(), np.zeros(3),
                            stand_feet(p, Rotation.identity()), np.tile(v, (4, 1))))
    contacts = [NONE] * n_fall + [ALL]
    for tau, want in ((0.5, truths[-1].v), (0.0, np.zeros(3))):
        outs = run(core(startup_velocity_time_constant=tau), Synth(seed=19), truths,
                   contacts)
        assert not outs[-2].ready and outs[-1].ready
        assert np.allclose(outs[-1].velocity_world, want, atol=0.05)


def _vertical_path(p0: np.ndarray, acc: list) -> list:
    """Torso positions and velocities for per-tick vertical accelerations: acc[k] acts over
    the tick that ends at sample k, which is how the filter reads an accelerometer sample."""
    p, v = p0.copy(), np.zeros(3)
    out = []
    for a in acc:
        a3 = np.array([0.0, 0.0, a])
        p = p + v * DT + 0.5 * a3 * DT * DT
        v = v + a3 * DT
        out.append((p, v, a3))
    return out


def _sink(t: float, depth: float, settle: float) -> tuple[float, float]:
    """How far a landing foot has sunk into a compliant ground t after touch-down, and how
    fast: ``depth`` within 15 ms (at up to 1.6 m/s for 15 mm, as in a hard landing in the
    MuJoCo model), then back to ``settle`` over 50 ms as the load peak passes."""
    t1, t2 = 0.015, 0.05
    if t <= 0.0 or depth <= 0.0:
        return 0.0, 0.0
    if t <= t1:
        return (depth * (1.0 - math.cos(math.pi * t / t1)) / 2,
                depth * math.pi / (2 * t1) * math.sin(math.pi * t / t1))
    if t <= t1 + t2:
        u = math.pi * (t - t1) / t2
        return (settle + (depth - settle) * (1.0 + math.cos(u)) / 2,
                -(depth - settle) * math.pi / (2 * t2) * math.sin(u))
    return settle, 0.0


def _hop(n_rest: int, n_push: int, a_up: float, n_land: int, rebound: float,
         sink: tuple[float, float] = (0.0, 0.0), n_fl: int | None = None):
    """Stand, push off at a_up for n_push ticks while the unloading feet spring back
    ``rebound`` out of the ground (last half of the push), fly with the legs held in the
    stand pose (n_fl ticks, by default until the torso is back at its stand height, so the
    feet land on the ground they left), land and brake to
    rest in 50 ms while the feet sink ``sink = (depth, settle)`` into the ground (see
    _sink). Returns truths, contacts, the landing ground z and (k_to, k_td)."""
    if n_fl is None:
        v_to, g = a_up * n_push * DT, -G[2]
        h_push = 0.5 * a_up * (n_push * DT) ** 2
        n_fl = int(round((v_to + math.sqrt(v_to ** 2 + 2.0 * g * h_push)) / g / DT))
    p0 = np.array([0.0, 0.0, PARAMS.stand_height])
    p_b = KIN.hip_positions + PARAMS.stand_foot_positions
    acc = [0.0] * (n_rest + 1) + [a_up] * n_push + [G[2]] * n_fl
    path = _vertical_path(p0, acc)
    v_td = path[-1][1][2] + G[2] * DT
    acc += [G[2]] + [-v_td / (25 * DT)] * 25 + [0.0] * (n_land - 26)
    path = _vertical_path(p0, acc)
    feet0 = p0 + p_b - [0.0, 0.0, rebound]  # loaded: sunk by the rebound
    truths, contacts = [], []
    k_to, k_td = n_rest + 1 + n_push, n_rest + 1 + n_push + n_fl
    half = n_push // 2
    feet_land = None
    for k, (p, v, a) in enumerate(path):
        if k < k_to:
            up = rebound * min(max(k - (k_to - half), 0) / half, 1.0)
            feet_v = np.zeros((4, 3))
            if k_to - half <= k < k_to:
                feet_v[:, 2] = rebound / (half * DT)
            tr = Truth(p, v, a, Rotation.identity(), np.zeros(3), feet0 + [0, 0, up], feet_v)
            contacts.append(ALL)
        elif k < k_td:
            tr = Truth(p, v, a, Rotation.identity(), np.zeros(3), p + p_b, np.tile(v, (4, 1)))
            contacts.append(NONE)
        else:
            if feet_land is None:
                feet_land = p + p_b
            depth, rate = _sink((k - k_td) * DT, *sink)
            tr = Truth(p, v, a, Rotation.identity(), np.zeros(3),
                       feet_land - [0.0, 0.0, depth], np.tile([0.0, 0.0, -rate], (4, 1)))
            contacts.append(ALL)
        truths.append(tr)
    ground = float(feet_land[0, 2] - R_FOOT) if feet_land is not None else 0.0
    return truths, contacts, ground, (k_to, k_td)


def test_feet_sinking_into_the_ground_at_a_landing_do_not_move_the_height() -> None:
    """A hard landing (2.4 m/s): the feet sink 15 mm into a compliant ground within 15 ms
    and spring back to 3 mm over 50 ms. The ground stays where the feet touched down, and
    through the sinking (in the touch-down ramp) the torso height follows the IMU, not the
    legs; the spring-back, at full trust, drags it by less than the sink. (The filter that
    took the raw kinematics at touch-down was 5 cm off here.)"""
    truths, contacts, ground, (k_to, k_td) = _hop(100, 50, 20.0, 150, rebound=0.0,
                                                  sink=(0.015, 0.003))
    assert truths[k_td].v[2] < -2.0 and abs(ground) < 0.005
    assert min(tr.feet[0, 2] for tr in truths) < ground + R_FOOT - 0.0145
    outs = run(core(), Synth(seed=20), truths, contacts)
    err = np.array([o.height_above_ground - (tr.p[2] - ground)
                    for o, tr in zip(outs[k_td:], truths[k_td:])])
    assert np.abs(err[:8]).max() < 0.004  # sinking
    assert np.abs(err).max() < 0.012  # springing back
    # the footholds are where the feet touched down (taken midway between the last swing
    # and the first contact tick: within v dt / 2 = 2.5 mm), the sinking does not lower them
    assert all(abs(o.ground_height - ground) < 0.0035 for o in outs[k_td + 25:])
    assert np.ptp([o.ground_height for o in outs[k_td + 25:]]) < 0.0005
    assert not any(o.imu_leg_mismatch or o.slipping.any() for o in outs)


def test_feet_springing_back_at_lift_off_do_not_bias_the_flight() -> None:
    """The torso accelerates up at 8 m/s^2 for 60 ms on the stance legs while the unloading
    feet spring back 3 mm out of the ground, then flies: the legs' velocity, biased by the
    feet's 0.1 m/s, is not what the flight integrates."""
    truths, contacts, _, (k_to, k_td) = _hop(100, 30, 8.0, 10, rebound=0.003, n_fl=150)
    outs = run(core(), Synth(seed=22), truths, contacts)
    err = np.array([o.height_above_ground - tr.p[2] for o, tr in zip(outs, truths)])
    assert abs(outs[k_to].velocity_world[2] - truths[k_to].v[2]) < 0.01
    assert np.abs(err[:k_td]).max() < 0.004


def test_landing_after_a_drifting_flight_blends_the_ground_in() -> None:
    """A hop with an accelerometer bias of 1 m/s^2 in the flight: the torso estimate drifts;
    at touch-down the new footholds carry that drift and the height above ground is pulled
    back to the truth smoothly (``ground_blend_time``), not in a step."""
    truths, contacts, ground, (k_to, k_td) = _hop(100, 30, 10.0, 100, rebound=0.0)
    assert abs(ground) < 0.005

    def mutate(k: int, meas: dict) -> None:
        if k_to <= k < k_td:
            meas["accel"] = meas["accel"] + [0.0, 0.0, 1.0]

    for blend in (0.02, 0.0):
        outs = run(core(ground_blend_time=blend), Synth(seed=24), truths, contacts,
                   mutate=mutate)
        err = np.array([o.height_above_ground - (tr.p[2] - (ground if k >= k_td else 0.0))
                        for k, (o, tr) in enumerate(zip(outs, truths))])
        assert err[k_td - 1] > 0.005  # the flight drifted
        step = np.abs(np.diff(err[k_td - 5:k_td + 20])).max()
        if blend > 0.0:
            assert step < 0.4 * err[k_td - 1]
            assert abs(err[k_td + 50]) < 0.002
        else:
            assert step > 0.8 * err[k_td - 1]  # the new footholds snap the ground


def _rolling_stance(v: np.ndarray, n: int) -> list:
    """Four-foot stance, the torso moving at v: the foot spheres roll as the shanks turn,
    so their centres move at w_shank x (0, 0, r)."""
    p0 = np.array([0.0, 0.0, PARAMS.stand_height]) - v * (n * DT / 2)
    feet = stand_feet(np.array([0.0, 0.0, PARAMS.stand_height]), Rotation.identity())
    feet_v = np.zeros((4, 3))
    out = []
    for k in range(n):
        p = p0 + v * k * DT
        # shank pitch rates from the joint rates of the current foot motion (2 iterations)
        for _ in range(2):
            for i in range(4):
                p_leg = feet[i] - p - KIN.hip_positions[i]
                q3 = KIN.ik(i, p_leg)
                qd3 = np.linalg.solve(KIN.jacobian(i, q3), feet_v[i] - v)
                w = np.array([qd3[0], (qd3[1] + qd3[2]) * math.cos(q3[0]),
                              (qd3[1] + qd3[2]) * math.sin(q3[0])])
                feet_v[i] = R_FOOT * np.array([w[1], -w[0], 0.0])
        out.append(Truth(p, v.copy(), np.zeros(3), Rotation.identity(), np.zeros(3),
                         feet.copy(), feet_v.copy()))
        feet = feet + feet_v * DT
    return out


def test_rolling_feet_do_not_bias_the_stance_velocity() -> None:
    """Torso at 1.5 m/s over four rolling foot spheres: the centres move forward at r times
    the shank rate (~8 cm/s here); the rolling model keeps the velocity, a point-foot model
    reads the torso that much slower."""
    v = np.array([1.5, 0.0, 0.0])
    truths = _rolling_stance(v, 200)
    assert np.mean([tr.feet_v[0, 0] for tr in truths]) > 0.05
    bias = {}
    for rolling in (True, False):
        outs = run(core(foot_rolling=rolling), Synth(seed=23), truths, [ALL] * 200)
        bias[rolling] = np.mean([o.velocity_world[0] - tr.v[0]
                                 for o, tr in zip(outs[100:], truths[100:])])
    assert abs(bias[True]) < 0.01
    assert bias[False] < -0.04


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
    est = core(slip_detection=slip_detection)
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
    assert err_off[k0:k1].max() > 0.15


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

    est = core()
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

    outs = run(core(), Synth(seed=5), truths, [ALL] * 30, mutate=mutate)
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

    outs = run(core(), Synth(seed=14), truths, [ALL] * 150, mutate=mutate)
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
    outs = run(core(), Synth(seed=15), truths, [ALL] * 250)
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
    outs = run(core(), Synth(seed=6), truths, contacts)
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
    outs = run(core(), Synth(seed=7), truths, [G1] * 200)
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
    outs = run(core(), Synth(seed=8, noise=False), truths, contacts)
    pitch = np.degrees([o.terrain_pitch for o in outs])
    assert abs(pitch[44]) < 0.1
    tau = EstimatorConfig().terrain_time_constant
    k_half = 55 + int(0.5 * tau / DT)
    assert -19.0 < pitch[k_half] < -1.0  # still on the way
    assert pitch[-1] == pytest.approx(-20.0, abs=0.5)


def test_contact_trust_input_deweights_a_leg() -> None:
    """A leg flagged in contact with trust 0 is not used; default trust ramps in."""
    truths = moving_stance(np.array([0.3, 0.0, 0.0]), 40)
    est = core()
    syn = Synth(seed=9)
    trust = np.array([1.0, 1.0, 1.0, 0.0])
    outs = [est.update(k * DT, DT, contact_flags4=ALL, contact_trust4=trust,
                       **syn.sense(tr)) for k, tr in enumerate(truths)]
    assert (outs[-1].stance == [True, True, True, False]).all()
    assert outs[1].trust[0] < outs[-1].trust[0] == pytest.approx(1.0)


def test_reset_forgets_state() -> None:
    """After reset() the filter waits for contact again and starts at the new origin."""
    truths = moving_stance(np.array([0.5, 0.0, 0.0]), 50)
    est = core()
    run(est, Synth(seed=10), truths, [ALL] * 50)
    est.reset(initial_xy=(2.0, -1.0))
    syn = Synth(seed=11)
    out = est.update(1.0, DT, contact_flags4=NONE, **syn.sense(truths[0]))
    assert not out.ready
    out = est.update(1.002, DT, contact_flags4=ALL, **syn.sense(truths[0]))
    assert out.ready and np.allclose(out.position[:2], [2.0, -1.0], atol=1e-3)


def test_leg_measurements_match_the_leg_kinematics() -> None:
    """The filter's inlined kinematics give what LegKinematics gives: R p_b and
    -R (J qd + w x p_b) for random joint angles, rates, attitude and body rate."""
    rng = np.random.default_rng(25)
    est = EstimatorCore(PARAMS)
    for _ in range(20):
        q12 = np.array(PARAMS.home_q) + rng.uniform(-0.4, 0.4, 12)
        qd12 = rng.normal(0.0, 3.0, 12)
        rot = Rotation.from_rotvec(rng.normal(0.0, 0.3, 3))
        est.R = rot.as_matrix()
        est.omega = rng.normal(0.0, 1.0, 3)
        rel, vel = est._leg_measurements(q12, qd12)
        for i in range(4):
            q3, qd3 = q12[3 * i:3 * i + 3], qd12[3 * i:3 * i + 3]
            p_b = KIN.foot_in_body(i, q3)
            assert np.allclose(rel[i], est.R @ p_b, atol=1e-12)
            want = -est.R @ (KIN.jacobian(i, q3) @ qd3 + np.cross(est.omega, p_b))
            assert np.allclose(vel[i], want, atol=1e-12)


def test_quat_to_matrix_matches_scipy() -> None:
    """The hot-path quaternion conversion agrees with scipy (w, x, y, z order)."""
    r = Rotation.from_euler("zyx", [0.7, -0.3, 0.2])
    x, y, z, w = r.as_quat()
    assert np.allclose(quat_to_matrix(np.array([w, x, y, z])), r.as_matrix(), atol=1e-12)


def _compliant_trot(n_steps: int, n_st: int = 150, depth: float = 0.02) -> tuple[list, list]:
    """Trot in place (torso at rest) on a compliant ground: each stance foot sinks ``depth``
    within 15 ms of its touch-down and springs back over the rest of the stance, as the
    MuJoCo model's feet do (2 cm deep at a 2 m/s trot); swing feet lift 5 cm."""
    p = np.array([0.0, 0.0, PARAMS.stand_height])
    feet0 = stand_feet(p, Rotation.identity())
    t1, t_st = 0.015, n_st * DT
    truths, contacts = [], []
    for s in range(n_steps):
        pair = G1 if s % 2 == 0 else ~G1
        for k in range(n_st):
            t = k * DT
            if t <= t1:
                d = depth * (1.0 - math.cos(math.pi * t / t1)) / 2
                dd = depth * math.pi / (2 * t1) * math.sin(math.pi * t / t1)
            else:
                d = depth * (t_st - t) / (t_st - t1)
                dd = -depth / (t_st - t1)
            u = math.pi * k / n_st
            lift, lift_v = 0.05 * math.sin(u), 0.05 * math.pi / t_st * math.cos(u)
            feet, feet_v = feet0.copy(), np.zeros((4, 3))
            feet[pair, 2] -= d
            feet_v[pair, 2] = -dd
            feet[~pair, 2] += lift
            feet_v[~pair, 2] = lift_v
            truths.append(Truth(p.copy(), np.zeros(3), np.zeros(3), Rotation.identity(),
                                np.zeros(3), feet, feet_v))
            contacts.append(pair.copy())
    return truths, contacts


def test_feet_springing_back_do_not_sink_the_height() -> None:
    """Feet that sink into the ground at touch-down and spring back through the stance bias
    the legs' vertical velocity (the touch-down ramp weighs the sink less than the rebound)
    and a foot state that lags its compression: without the lift-off height measurement
    (a foot leaves the ground where it touched it) /odom z goes down every step; with it,
    far less."""
    truths, contacts = _compliant_trot(20)
    errs = {}
    for std in (None, 0.0):
        kw = {} if std is None else {"foot_liftoff_height_meas_noise": std}
        outs = run(core(**kw), Synth(seed=31), truths, contacts)
        errs[std] = np.array([o.position[2] - tr.p[2] for o, tr in zip(outs, truths)])
    # the stimulus: the stance feet move in the ground (2 cm down, then back up)
    sink = np.array([tr.feet[G1, 2].min() - truths[0].feet[G1, 2].min() for tr in truths[:150]])
    assert sink.min() < -0.019 and abs(sink[-1]) < 0.001
    # over the last 10 steps: without, the height sinks step by step (3.4 mm a step)
    sunk = {k: e[-1] - e[1500] for k, e in errs.items()}
    assert sunk[0.0] < -0.02, sunk
    assert abs(sunk[None]) < 0.25 * abs(sunk[0.0]), sunk  # with: a fifth of that
    assert np.abs(errs[None]).max() < 0.015, np.abs(errs[None]).max()
