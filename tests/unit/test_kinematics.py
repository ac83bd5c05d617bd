"""LegKinematics against MuJoCo's own foot sites and site Jacobians, and IK round trips."""
import math

import mujoco
import numpy as np
import pytest
from scalf_description.kinematics import LegKinematics, leg_index
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_sim import mjcf

N_SAMPLES = 1000


@pytest.fixture(scope="module")
def params():
    return load_robot_params()


@pytest.fixture(scope="module")
def kin(params):
    return LegKinematics(params)


@pytest.fixture(scope="module")
def model(params):
    return mjcf.load_model("flat", params)


def _addr(model, leg):
    jids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, f"{leg}_{j}")
            for j in ("hip_roll", "hip_pitch", "knee")]
    assert min(jids) >= 0
    return [model.jnt_qposadr[j] for j in jids], [model.jnt_dofadr[j] for j in jids]


@pytest.mark.parametrize("leg", LEG_NAMES)
def test_fk_and_jacobian_match_mujoco(params, kin, model, leg):
    """Torso held at the origin with identity orientation, so world = body frame; leg frame
    = body frame shifted by hip_positions[i]."""
    i = LEG_NAMES.index(leg)
    data = mujoco.MjData(model)
    root = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                               mjcf.ROOT_JOINT)]
    qadr, vadr = _addr(model, leg)
    site = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, f"{leg}_foot")
    assert site >= 0
    rng = np.random.default_rng(100 + i)
    qs = rng.uniform(-math.pi, math.pi, size=(N_SAMPLES, 3))
    jacp = np.zeros((3, model.nv))
    p_mj = np.zeros((N_SAMPLES, 3))
    j_mj = np.zeros((N_SAMPLES, 3, 3))
    for k, q in enumerate(qs):
        data.qpos[:] = model.qpos0
        data.qpos[root:root + 7] = (0, 0, 0, 1, 0, 0, 0)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_jacSite(model, data, jacp, None, site)
        p_mj[k] = data.site_xpos[site] - params.hip_positions[i]
        j_mj[k] = jacp[:, vadr]
        # scalar fast path
        np.testing.assert_allclose(kin.fk(leg, q), p_mj[k], atol=1e-9, rtol=0)
        np.testing.assert_allclose(kin.jacobian(i, q), j_mj[k], atol=1e-9, rtol=0)
        np.testing.assert_allclose(kin.foot_in_body(i, q), data.site_xpos[site],
                                   atol=1e-9, rtol=0)
    # vectorised path
    np.testing.assert_allclose(kin.fk(i, qs), p_mj, atol=1e-9, rtol=0)
    np.testing.assert_allclose(kin.jacobian(i, qs), j_mj, atol=1e-9, rtol=0)


def test_all_legs_helpers(params, kin):
    rng = np.random.default_rng(7)
    q12 = rng.uniform(params.joint_lower, params.joint_upper)
    feet = kin.fk_all(q12)
    jac = kin.jacobian_all(q12)
    for i in range(4):
        np.testing.assert_array_equal(feet[i], kin.fk(i, q12[3 * i:3 * i + 3]))
        np.testing.assert_array_equal(jac[i], kin.jacobian(i, q12[3 * i:3 * i + 3]))
    np.testing.assert_allclose(kin.foot_in_body_all(q12), feet + params.hip_positions)
    with pytest.raises(ValueError):
        kin.fk_all(np.zeros(11))


@pytest.mark.parametrize("leg", range(4))
def test_ik_round_trip(params, kin, leg):
    rng = np.random.default_rng(200 + leg)
    lo, hi = params.joint_lower[3 * leg:3 * leg + 3], params.joint_upper[3 * leg:3 * leg + 3]
    qs = rng.uniform(lo, hi, size=(N_SAMPLES, 3))
    n_branch = 0
    for q in qs:
        p = kin.fk(leg, q)
        q_ik = kin.ik(leg, p)
        np.testing.assert_allclose(kin.fk(leg, q_ik), p, atol=1e-9, rtol=0)
        # IK branch: leg below the roll axis in the rolled frame, knee sign of the leg
        c = -params.l1 * math.cos(q[1]) - params.l2 * math.cos(q[1] + q[2])
        if c < -1e-3:
            n_branch += 1
            np.testing.assert_allclose(q_ik, q, atol=1e-7, rtol=0)
    assert n_branch > N_SAMPLES // 2


def test_home_pose_is_ik_of_stand(params, kin):
    for i in range(4):
        q = kin.ik(i, params.stand_foot_positions[i])
        np.testing.assert_allclose(q, params.home_q[3 * i:3 * i + 3], atol=1e-12)
        assert np.sign(q[2]) == params.knee_sign[i]
        p_body = kin.foot_in_body(i, params.home_q[3 * i:3 * i + 3])
        # foot sphere touches the ground when the torso is at H_s
        assert p_body[2] == pytest.approx(params.foot_radius - params.stand_height, abs=1e-9)
        assert p_body[2] - params.hip_positions[i, 2] == pytest.approx(params.leg_stand_z)
    np.testing.assert_allclose(kin.ik_all(params.stand_foot_positions), params.home_q,
                               atol=1e-12)


def test_ik_out_of_reach(params, kin):
    reach = params.l1 + params.l2
    with pytest.raises(ValueError, match="out of reach"):
        kin.ik("rf", (0.0, -params.l0, -(reach + 0.01)))
    with pytest.raises(ValueError, match="out of reach"):
        kin.ik("lf", (0.0, params.l0, -0.5 * abs(params.l1 - params.l2)))
    with pytest.raises(ValueError, match="roll axis"):
        kin.ik("rh", (0.3, 0.0, 0.0))
    with pytest.raises(ValueError):
        kin.ik("lh", (np.nan, 0.0, -0.7))
    # just inside the reach works and is nearly straight
    q = kin.ik("lh", (0.0, params.l0, -(reach - 1e-6)))
    assert abs(q[2]) < 0.01


def test_leg_index():
    assert [leg_index(n) for n in LEG_NAMES] == [0, 1, 2, 3]
    assert leg_index("LH") == 3
    with pytest.raises(ValueError):
        leg_index("xx")
    with pytest.raises(ValueError):
        leg_index(4)
    assert JOINT_NAMES[:3] == ("rf_hip_roll", "rf_hip_pitch", "rf_knee")
