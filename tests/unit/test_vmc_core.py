"""Unit tests of scalf_vmc: leg control signs, gain ramps, the eq. 10 wrench and VmcCore."""
from __future__ import annotations

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from scalf_description.kinematics import LegKinematics
from scalf_description.params import load_robot_params
from scalf_vmc.interfaces import Attitude, TorsoEstimate, TorsoTargets, quat_from_rpy
from scalf_vmc.leg_control import (
    GainRamp,
    LegGains,
    clamp_torques,
    stance_torque,
    swing_force,
    swing_torque,
)
from scalf_vmc.vmc_core import (
    VmcCore,
    VmcFootTargets,
    VmcGains,
    load_vmc_gains,
    vmc_gains_from_dict,
)
from scalf_vmc.wrench import TorsoFeedback, TorsoGains, virtual_wrench

PARAMS = load_robot_params()
KIN = LegKinematics(PARAMS)
MG = PARAMS.total_mass * PARAMS.gravity
ALL = (True, True, True, True)
NONE = (False, False, False, False)


def standing_q(height: float, roll: float = 0.0, pitch: float = 0.0) -> np.ndarray:
    """Joint angles with the feet on flat ground (z = 0) under the stand foot xy, torso
    centre at `height` with the given roll / pitch."""
    r = Attitude().update(quat_from_rpy(roll, pitch, 0.0)).r_rp  # body -> world, yaw 0
    q = np.zeros(12)
    for i in range(4):
        foot_body_home = PARAMS.hip_positions[i] + PARAMS.stand_foot_positions[i]
        foot_world = np.array([foot_body_home[0], foot_body_home[1], PARAMS.foot_radius])
        base = np.array([0.0, 0.0, height])
        foot_leg = r.T @ (foot_world - base) - PARAMS.hip_positions[i]
        q[3 * i:3 * i + 3] = KIN.ik(i, foot_leg)
    return q


def stand_state(height: float = PARAMS.stand_height, vz: float = 0.0, roll: float = 0.0,
                pitch: float = 0.0) -> TorsoEstimate:
    return TorsoEstimate(position=np.array([0.0, 0.0, height]),
                         quat_wxyz=quat_from_rpy(roll, pitch, 0.0),
                         lin_vel_world=np.array([0.0, 0.0, vz]))


# ---------------------------------------------------------------- leg control signs
@pytest.mark.parametrize("leg", range(4))
def test_stance_torque_lifts_body_virtual_work(leg: int) -> None:
    """Standing, tau = -J^T f_grf (f_grf up, the ground pushing the robot) must do positive
    work when the body rises with the foot fixed: the foot moves down by eps in the leg
    frame, dq from the IK (not from J), and tau . dq = f_z eps > 0. The knee alone also
    does positive work (it is the joint holding the body up, the extension direction)."""
    q = PARAMS.home_q[3 * leg:3 * leg + 3]
    f_grf = np.array([0.0, 0.0, MG / 4])
    tau = stance_torque(KIN.jacobian(leg, q), f_grf)
    eps = 1e-5
    p = KIN.fk(leg, q)
    dq = KIN.ik(leg, p + np.array([0.0, 0.0, -eps])) - q
    work = float(tau @ dq)
    assert work > 0.0
    assert work == pytest.approx(f_grf[2] * eps, rel=1e-3)
    assert tau[2] * dq[2] > 0.0  # knee pushes the body up
    # Extension reduces |q_knee| (knee_sign gives the bend direction).
    assert np.sign(tau[2]) == -PARAMS.knee_sign[leg]
    assert abs(tau[2]) > 100.0  # ~ MG/4 x 0.238 m = 175 N m


def test_swing_spring_pulls_foot_to_target() -> None:
    """Eq. 12: the spring force points from the foot to the target; the damper opposes
    velocity; tau = J^T f does positive work moving the foot towards the target."""
    kp, kd = np.array([5000.0, 5000.0, 8000.0]), np.array([200.0, 250.0, 200.0])
    leg = 1
    q = PARAMS.home_q[3:6]
    p = KIN.fk(leg, q)
    target = p + np.array([0.05, -0.02, 0.04])
    f = swing_force(kp, kd, target, p, np.zeros(3), np.zeros(3))
    assert float(f @ (target - p)) > 0.0
    np.testing.assert_allclose(f, kp * (target - p))
    f_d = swing_force(kp, kd, p, p, np.zeros(3), np.array([0.3, 0.0, -0.2]))
    np.testing.assert_allclose(f_d, [-60.0, 0.0, 40.0])
    tau = swing_torque(KIN.jacobian(leg, q), f)
    step = 1e-5 * (target - p) / np.linalg.norm(target - p)
    dq = KIN.ik(leg, p + step) - q
    assert float(tau @ dq) == pytest.approx(float(f @ step), rel=1e-3)
    assert float(tau @ dq) > 0.0


def test_gain_ramp_linear_and_ends_at_target() -> None:
    swing = LegGains(np.array([5000.0, 5000.0, 8000.0]), np.array([200.0, 250.0, 200.0]),
                     0.0)
    stance = LegGains(np.array([100.0, 200.0, 300.0]), np.array([10.0, 20.0, 30.0]), 1.0)
    ramp = GainRamp(swing)
    ramp.start(stance, 0.05)
    dt = 0.005
    kps, ws = [ramp.current.kp.copy()], [ramp.current.force_weight]
    for _ in range(14):
        g = ramp.step(dt)
        kps.append(g.kp.copy())
        ws.append(g.force_weight)
    kps, ws = np.array(kps), np.array(ws)
    # Linear: the first 11 samples (t = 0..0.05) are on the straight line.
    t = np.arange(11) * dt
    expect = swing.kp + (stance.kp - swing.kp) * (t / 0.05)[:, None]
    np.testing.assert_allclose(kps[:11], expect, rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(ws[:11], t / 0.05, atol=1e-9)
    # Ends exactly at the target and stays there.
    assert ramp.done
    np.testing.assert_array_equal(kps[10:], np.tile(stance.kp, (5, 1)))
    np.testing.assert_array_equal(ramp.current.kd, stance.kd)
    assert ramp.current.force_weight == 1.0
    # Restart mid-way: continuous (starts from the current value), linear to the new one.
    ramp.start(swing, 0.1)
    np.testing.assert_array_equal(ramp.current.kp, stance.kp)
    ramp.step(0.05)
    np.testing.assert_allclose(ramp.current.kp, (stance.kp + swing.kp) / 2)


def test_clamp_torques() -> None:
    tau = np.array([5000.0, -5000.0, 10.0, np.nan])
    lim = np.array([1000.0, 1200.0, 1400.0, 1000.0])
    clamped = np.zeros(4, dtype=bool)
    assert clamp_torques(tau, lim, clamped) == 3
    np.testing.assert_array_equal(tau, [1000.0, -1200.0, 10.0, 0.0])
    np.testing.assert_array_equal(clamped, [True, True, False, True])


# ---------------------------------------------------------------- eq. 10 wrench
def test_virtual_wrench_signs() -> None:
    """Each term restores its error in REP-103: low -> push up; rolled left-side-up
    (roll > 0) -> T_x < 0; nose down (pitch > 0) -> T_y < 0; too slow -> push forward;
    yawing left too fast -> T_z < 0."""
    gains = TorsoGains()
    tg = TorsoTargets(height=0.81, vx=1.0)
    fb = TorsoFeedback(height=0.80, height_rate=-0.1, vx=0.8, vy=0.1, roll=0.05,
                       pitch=0.04, roll_rate=0.2, pitch_rate=0.1, yaw_rate=0.3)
    w = virtual_wrench(gains, fb, tg, 0.81)
    assert w[0] == pytest.approx(gains.k_x * 0.2 + gains.k_fx * 1.0)
    assert w[1] == pytest.approx(-gains.k_y * 0.1)
    assert w[2] == pytest.approx(gains.k_z * 0.01 + gains.d_z * 0.1)
    assert w[3] == pytest.approx(-gains.k_alpha * 0.05 - gains.d_alpha * 0.2)
    assert w[4] == pytest.approx(-gains.k_beta * 0.04 - gains.d_beta * 0.1)
    assert w[5] == pytest.approx(-gains.k_omega * 0.3)
    # Separate damping: zero stiffness, the damping terms remain.
    g2 = replace(gains, k_z=0.0, k_alpha=0.0, k_beta=0.0)
    w2 = virtual_wrench(g2, fb, tg, 0.81)
    assert w2[2] == pytest.approx(gains.d_z * 0.1)
    assert w2[3] == pytest.approx(-gains.d_alpha * 0.2)


def test_feedback_frames() -> None:
    """Velocities are rotated into the yaw frame; rates come from omega_H = R_rp omega_B."""
    st = TorsoEstimate(position=np.array([1.0, 2.0, 0.8]),
                       quat_wxyz=quat_from_rpy(0.0, 0.3, np.pi / 2),
                       lin_vel_world=np.array([0.0, 1.0, 0.2]),
                       ang_vel_body=np.array([0.0, 0.5, 0.0]))
    att = Attitude().update(st.quat_wxyz)
    assert (att.roll, att.pitch, att.yaw) == pytest.approx((0.0, 0.3, np.pi / 2))
    fb = TorsoFeedback().update(st, att)
    assert (fb.vx, fb.vy) == pytest.approx((1.0, 0.0))  # heading +y world = forward
    assert fb.pitch_rate == pytest.approx(0.5)
    assert fb.height == 0.8 and fb.height_rate == 0.2
    # Body-z rotation of a pitched torso: world-z component cos(pitch), roll-axis sin.
    st.ang_vel_body = np.array([0.0, 0.0, 1.0])
    fb.update(st, att)
    assert fb.yaw_rate == pytest.approx(np.cos(0.3))
    assert fb.roll_rate == pytest.approx(np.sin(0.3))


# ---------------------------------------------------------------- VmcCore
def test_stand_forces_and_torques() -> None:
    """4 stance feet, no targets, at the stand: each foot carries m g / 4, torques are
    -J^T f and the knees push up."""
    core = VmcCore(PARAMS)
    q = standing_q(PARAMS.stand_height)
    np.testing.assert_allclose(q, PARAMS.home_q, atol=1e-9)
    tau, rep = core.compute(stand_state(), q, np.zeros(12), ALL, dt=0.002)
    assert rep.qp_status == "solved"
    np.testing.assert_allclose(rep.wrench, 0.0, atol=1e-9)
    np.testing.assert_allclose(rep.forces[:, 2], MG / 4, rtol=1e-3)
    np.testing.assert_allclose(rep.forces[:, :2], 0.0, atol=1e-3)
    for i in range(4):
        expect = -KIN.jacobian(i, q[3 * i:3 * i + 3]).T @ rep.forces_body[i]
        np.testing.assert_allclose(tau[3 * i:3 * i + 3], expect, atol=1e-9)
        assert np.sign(tau[3 * i + 2]) == -PARAMS.knee_sign[i]
    assert rep.n_clamped == 0


def test_holds_stand_height_vertical_sim() -> None:
    """Vertical point-mass sim with the feet fixed on flat ground: started 3 cm low and
    at rest, the body settles at H_s = 0.81 m (height loop and gravity compensation)."""
    core = VmcCore(PARAMS)
    m, dt = PARAMS.total_mass, 0.002
    h, vz = PARAMS.stand_height - 0.03, 0.0
    for _ in range(600):
        q = standing_q(h)
        qd = np.zeros(12)
        for i in range(4):  # feet fixed: the foot moves at -vz in the leg frame
            qd[3 * i:3 * i + 3] = np.linalg.solve(KIN.jacobian(i, q[3 * i:3 * i + 3]),
                                                  [0.0, 0.0, -vz])
        _, rep = core.compute(stand_state(h, vz), q, qd, ALL, dt=dt)
        fz = rep.forces.sum(axis=0)[2]  # QP frame is yaw-aligned: world z
        vz += (fz / m - PARAMS.gravity) * dt
        h += vz * dt
    assert h == pytest.approx(PARAMS.stand_height, abs=1e-3)
    assert abs(vz) < 1e-2


def test_roll_disturbance_unloads_the_high_side() -> None:
    """Rolled left-side-up (roll > 0, REP-103), the restoring torque T_x < 0 comes from the
    right feet pushing harder than the left ones, and the net contact torque about the COM
    (yaw frame) matches T_x up to the W regularisation shrink (~2 % here)."""
    core = VmcCore(PARAMS)
    roll = 0.05
    q = standing_q(PARAMS.stand_height, roll=roll)
    _, rep = core.compute(stand_state(roll=roll), q, np.zeros(12), ALL, dt=0.002)
    assert rep.wrench[3] < 0.0
    fz = rep.forces[:, 2]
    assert fz[0] > fz[1] and fz[2] > fz[3]  # right (RF, RH) > left (LF, LH)
    torque = np.cross(rep.feet, rep.forces).sum(axis=0)
    assert torque[0] == pytest.approx(rep.wrench[3], rel=0.05)


@pytest.mark.parametrize("frame", ["yaw", "body"])
def test_pitched_static_equilibrium_both_frames(frame: str) -> None:
    """Torso pitched 0.15 rad nose-down with the pitch as target (zero virtual wrench):
    the contact forces in the world sum to m g up in either QP frame. In the body frame
    this checks eq. 9's G_x sign: a flipped sign would miss by 2 m g sin(pitch) = 880 N.
    The net torque about the COM is zero with the real (rotated) foot positions."""
    gains = VmcGains(qp_frame=frame)
    core = VmcCore(PARAMS, gains)
    pitch = 0.15
    q = standing_q(PARAMS.stand_height, pitch=pitch)
    tg = TorsoTargets(pitch=pitch)
    _, rep = core.compute(stand_state(pitch=pitch), q, np.zeros(12), ALL,
                          torso_targets=tg, dt=0.002)
    assert rep.qp_status == "solved"
    np.testing.assert_allclose(rep.wrench, 0.0, atol=1e-6)
    r = Attitude().update(quat_from_rpy(0.0, pitch, 0.0)).r_rp
    f_world = (r @ rep.forces_body.T).T
    np.testing.assert_allclose(f_world.sum(axis=0), [0.0, 0.0, MG], atol=3.0)
    # Torque balance about the COM, in the world, with the feet where they are.
    feet_world = np.array([r @ KIN.foot_in_body(i, q[3 * i:3 * i + 3]) for i in range(4)])
    np.testing.assert_allclose(np.cross(feet_world, f_world).sum(axis=0), 0.0, atol=1.0)


def test_zero_stance_is_swing_only() -> None:
    """No stance foot: no QP force; each leg's torque is J^T of the eq. 12 force."""
    core = VmcCore(PARAMS)
    q = PARAMS.home_q.copy()
    qd = np.linspace(-0.5, 0.5, 12)
    tgt = PARAMS.stand_foot_positions + np.array([0.05, 0.0, 0.08])
    lt = VmcFootTargets(position=tgt, velocity=np.zeros((4, 3)))
    core.compute(stand_state(), q, qd, NONE, lt, dt=0.002)  # first tick: swing gains set
    tau, rep = core.compute(stand_state(), q, qd, NONE, lt, dt=0.002)
    assert rep.qp_status == "no_stance"
    np.testing.assert_array_equal(rep.forces, 0.0)
    g = core.gains
    for i in range(4):
        qi = q[3 * i:3 * i + 3]
        jac = KIN.jacobian(i, qi)
        v = jac @ qd[3 * i:3 * i + 3]
        f = np.array(g.swing_kp) * (tgt[i] - KIN.fk(i, qi)) - np.array(g.swing_kd) * v
        np.testing.assert_allclose(tau[3 * i:3 * i + 3], jac.T @ f, atol=1e-9)
        np.testing.assert_allclose(rep.swing_forces[i], f, atol=1e-9)


def test_touchdown_ramp_opens_force_capacity_linearly() -> None:
    """A swing leg touching down (mask False -> True) ramps its QP f_z capacity 0 -> 1
    over touchdown_ramp_time and its spring from swing to stance gains; a lift-off drops
    the capacity at once and ramps the spring back to the swing gains."""
    gains = VmcGains(touchdown_ramp_time=0.02, liftoff_ramp_time=0.01)
    core = VmcCore(PARAMS, gains)
    q, st, dt = PARAMS.home_q, stand_state(), 0.002
    three = (True, True, True, False)
    core.compute(st, q, np.zeros(12), three, dt=dt)
    weights, fz3 = [], []
    for _ in range(13):
        _, rep = core.compute(st, q, np.zeros(12), ALL, dt=dt)
        weights.append(rep.force_weight[3])
        fz3.append(rep.forces[3, 2])
        p = gains.qp
        assert rep.forces[3, 2] <= p.f_min + weights[-1] * (p.f_max - p.f_min) + 1e-3
    np.testing.assert_allclose(weights[:11], np.arange(11) * dt / 0.02, atol=1e-9)
    assert weights[-1] == 1.0
    assert fz3[0] == pytest.approx(gains.qp.f_min, abs=1e-3)  # no load at touch-down
    assert fz3[-1] == pytest.approx(MG / 4, rel=1e-2)
    np.testing.assert_array_equal(core.ramps[3].current.kp, gains.stance_kp)
    # Lift-off of RH: capacity 0 at once, spring ramps stance -> swing in 5 ticks.
    mask = (True, True, False, True)
    _, rep = core.compute(st, q, np.zeros(12), mask, dt=dt)
    assert rep.force_weight[2] == 0.0 and np.all(rep.forces[2] == 0.0)
    kp = [core.ramps[2].current.kp[0]]
    for _ in range(6):
        core.compute(st, q, np.zeros(12), mask, dt=dt)
        kp.append(core.ramps[2].current.kp[0])
    np.testing.assert_allclose(kp[:6], np.arange(6) * dt / 0.01 * gains.swing_kp[0])
    assert kp[-1] == gains.swing_kp[0]


def test_ramp_mask_switches_without_ramp() -> None:
    core = VmcCore(PARAMS)
    q, st = PARAMS.home_q, stand_state()
    core.compute(st, q, np.zeros(12), (True, True, True, False), dt=0.002)
    _, rep = core.compute(st, q, np.zeros(12), ALL, dt=0.002, ramp_mask4=(True,) * 3 + (False,))
    assert rep.force_weight[3] == 1.0


def test_torque_clamping_to_robot_limits() -> None:
    """A huge height error saturates the knees at the robot's torque limits."""
    core = VmcCore(PARAMS)
    tau, rep = core.compute(stand_state(), PARAMS.home_q, np.zeros(12), ALL,
                            torso_targets=TorsoTargets(height=1.2), dt=0.002)
    assert rep.n_clamped > 0
    assert np.all(np.abs(tau) <= PARAMS.torque_limits + 1e-9)
    assert np.any(np.abs(rep.tau_unclamped) > PARAMS.torque_limits)
    np.testing.assert_array_equal(np.abs(tau[rep.clamped]), PARAMS.torque_limits[rep.clamped])


def test_core_fallback_keeps_torques_finite() -> None:
    core = VmcCore(PARAMS)
    q = PARAMS.home_q
    tau0, _ = core.compute(stand_state(), q, np.zeros(12), ALL, dt=0.002)
    core.qp.fail_next()
    tau1, rep = core.compute(stand_state(), q, np.zeros(12), ALL, dt=0.002)
    assert rep.qp_status == "fallback_previous" and rep.fallback_count == 1
    np.testing.assert_allclose(tau1, tau0)


def test_torque_loop_closes_on_the_measured_effort() -> None:
    """With the torque loop on, the command is tau + K (tau - effort) per leg by its stance
    flag; without a reading (effort12 None) it stays open."""
    gains = replace(VmcGains(), torque_loop_gain_stance=2.0, torque_loop_gain_swing=0.5)
    q, qd = standing_q(PARAMS.stand_height), np.zeros(12)
    stance = (True, False, False, True)
    tau0, _ = VmcCore(PARAMS).compute(stand_state(), q, qd, stance, dt=0.002)
    effort = 0.9 * tau0
    core = VmcCore(PARAMS, gains)
    open_loop, _ = core.compute(stand_state(), q, qd, stance, dt=0.002)
    np.testing.assert_allclose(open_loop, tau0, atol=1e-9)
    core = VmcCore(PARAMS, gains)
    tau, _ = core.compute(stand_state(), q, qd, stance, dt=0.002, effort12=effort)
    k = np.repeat([2.0, 0.5, 0.5, 2.0], 3)
    np.testing.assert_allclose(tau, tau0 + k * 0.1 * tau0, atol=1e-9)
    assert np.abs(tau - tau0).max() > 1.0                  # the stimulus: a 10 % shortfall
    with pytest.raises(ValueError, match="torque_loop_gain_swing"):
        vmc_gains_from_dict({"vmc": {"torque_loop_gain_swing": -1.0}})


def test_config_file_matches_defaults_and_rejects_typos() -> None:
    """config/vmc.yaml loads, and equals the dataclass defaults (one source of values)."""
    assert load_vmc_gains() == VmcGains()
    with pytest.raises(ValueError, match="vmc.torso.k_zz"):
        vmc_gains_from_dict({"vmc": {"torso": {"k_zz": 1.0}}})
    with pytest.raises(ValueError, match="qp_frame"):
        vmc_gains_from_dict({"vmc": {"qp_frame": "world"}})
    g = vmc_gains_from_dict({"/**": {"ros__parameters": {"vmc": {"torso": {"k_z": 5e4}}}}})
    assert g.torso.k_z == 5e4


def test_core_does_not_import_rclpy() -> None:
    code = ("import sys; import scalf_vmc.vmc_core; "
            "sys.exit(1 if 'rclpy' in sys.modules else 0)")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={"PYTHONPATH": ":".join(p for p in sys.path if p)})
    assert res.returncode == 0, res.stderr


def test_terrain_cone_follows_the_slope() -> None:
    """On a 30 deg down slope (terrain_pitch 0.52 rad), standing with the torso pitched
    0.15 rad (the feet stay in reach): the forces hold the robot (m g up in the world) and
    each foot's force is inside the pyramid about the slope normal (mu_x along the slope,
    mu_y across).
    Within the deadband the QP stays on world z: the result equals terrain_pitch 0."""
    gains = VmcGains()
    pitch = 0.15
    q = standing_q(PARAMS.stand_height, pitch=pitch)
    tg = TorsoTargets(pitch=pitch)
    st = stand_state(pitch=pitch)
    slope = replace(st, terrain_pitch=0.52)
    _, rep = VmcCore(PARAMS, gains).compute(slope, q, np.zeros(12), ALL, torso_targets=tg,
                                            dt=0.002)
    assert rep.qp_status == "solved"
    r = Attitude().update(quat_from_rpy(0.0, pitch, 0.0)).r_rp
    f_world = (r @ rep.forces_body.T).T
    np.testing.assert_allclose(f_world.sum(axis=0), [0.0, 0.0, MG], atol=5.0)
    np.testing.assert_allclose(rep.forces, f_world, atol=1e-6)  # reported in H
    tilt = 0.52 - gains.terrain_cone_deadband
    c, s = np.cos(tilt), np.sin(tilt)
    rt = np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])  # terrain axes in H
    f_t = f_world @ rt
    assert np.all(np.abs(f_t[:, 0]) <= gains.terrain_mu_x * f_t[:, 2] + 1e-3)
    assert np.all(np.abs(f_t[:, 1]) <= gains.terrain_mu_y * f_t[:, 2] + 1e-3)
    # Gravity on the slope needs |f_x| / f_z = tan(tilt) in the terrain frame.
    assert abs(f_t[:, 0].sum()) / f_t[:, 2].sum() == pytest.approx(np.tan(tilt), abs=0.02)
    flat = VmcCore(PARAMS, gains).compute(st, q, np.zeros(12), ALL, torso_targets=tg,
                                          dt=0.002)[0]
    small = VmcCore(PARAMS, gains).compute(replace(st, terrain_pitch=0.04), q, np.zeros(12),
                                           ALL, torso_targets=tg, dt=0.002)[0]
    np.testing.assert_array_equal(flat, small)
    off = VmcCore(PARAMS, replace(gains, terrain_cone_deadband=-1.0)).compute(
        slope, q, np.zeros(12), ALL, torso_targets=tg, dt=0.002)[0]
    np.testing.assert_array_equal(flat, off)
