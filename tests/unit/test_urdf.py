"""The URDF and the kinematic tree of scalf_description.urdf against MuJoCo and kinematics.py.

At random joint configurations every link's pose from yourdfpy's forward kinematics of the
URDF, and from RobotTree's own joint transforms, equals the MuJoCo body or site it stands
for (torso at the origin), and the feet equal LegKinematics' foot positions."""
import io
import math

import mujoco
import numpy as np
import pytest
import yourdfpy
from scalf_description.kinematics import LegKinematics
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_description.urdf import (
    BASE_LINK, IMU_LINK, RANGE_LINK, link_name, quat_to_matrix, robot_tree, urdf_xml)
from scalf_sim import mjcf

N_CONFIGS = 1000
TOL = 1e-9
# range_link has the beam on x (sensor_msgs/Range), the MuJoCo site on z: R_link = R_site Ry(-90)
RY_M90 = np.array(((0.0, 0.0, -1.0), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0)))


@pytest.fixture(scope="module")
def robot():
    return load_robot_params()


@pytest.fixture(scope="module")
def urdf(robot):
    return yourdfpy.URDF.load(io.StringIO(urdf_xml(robot)), load_meshes=False)


@pytest.fixture(scope="module")
def mj(robot):
    m = mjcf.load_model("flat", robot)
    return m, mujoco.MjData(m)


def _mj_targets(m) -> dict[str, tuple[str, int, np.ndarray]]:
    """URDF link -> (MuJoCo object kind, id, rotation from the MuJoCo frame to the link's)."""
    def oid(kind, name):
        i = mujoco.mj_name2id(m, kind, name)
        assert i >= 0, name
        return i

    body, site = mujoco.mjtObj.mjOBJ_BODY, mujoco.mjtObj.mjOBJ_SITE
    out = {BASE_LINK: ("body", oid(body, mjcf.TORSO_BODY), np.eye(3)),
           IMU_LINK: ("site", oid(site, "imu"), np.eye(3)),
           RANGE_LINK: ("site", oid(site, "range"), RY_M90)}
    for leg in LEG_NAMES:
        for part in ("hip", "thigh", "shank"):
            out[link_name(leg, part)] = ("body", oid(body, f"{leg}_{part}"), np.eye(3))
        out[link_name(leg, "foot")] = ("site", oid(site, f"{leg}_foot"), np.eye(3))
    return out


def _mj_poses(m, d, q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """MuJoCo pose (rotation, position) of every URDF link at q, torso at the origin."""
    root = m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, mjcf.ROOT_JOINT)]
    d.qpos[:] = 0.0
    d.qpos[root:root + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
    for name, v in zip(JOINT_NAMES, q):
        d.qpos[m.jnt_qposadr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)]] = v
    mujoco.mj_kinematics(m, d)
    out = {}
    for link, (kind, i, fix) in _mj_targets(m).items():
        if kind == "body":
            rot = np.zeros(9)
            mujoco.mju_quat2Mat(rot, d.xquat[i])
            np.testing.assert_allclose(rot.reshape(3, 3), d.xmat[i].reshape(3, 3), atol=1e-12)
            out[link] = (rot.reshape(3, 3) @ fix, d.xpos[i].copy())
        else:
            out[link] = (d.site_xmat[i].reshape(3, 3) @ fix, d.site_xpos[i].copy())
    return out


def _urdf_poses(u, q) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    u.update_cfg(dict(zip(JOINT_NAMES, q)))
    out = {}
    for link in u.link_map:
        t = u.get_transform(link, u.base_link)
        out[link] = (t[:3, :3], t[:3, 3])
    return out


def _max_error(a, b) -> float:
    assert set(a) == set(b), sorted(set(a) ^ set(b))
    return max(max(np.max(np.abs(a[k][0] - b[k][0])), np.max(np.abs(a[k][1] - b[k][1])))
               for k in a)


def _configs(robot, n=N_CONFIGS, seed=22):
    rng = np.random.default_rng(seed)
    return rng.uniform(robot.joint_lower, robot.joint_upper, size=(n, len(JOINT_NAMES)))


def test_urdf_is_valid_and_has_every_link_and_joint(robot, urdf, mj):
    m, _ = mj
    assert urdf.validate(), urdf.errors
    tree = robot_tree(robot)
    assert urdf.base_link == BASE_LINK
    assert set(urdf.link_map) == {lk.name for lk in tree.links} == set(_mj_targets(m))
    assert len(urdf.link_map) == 1 + 4 * 4 + 2
    assert tuple(urdf.actuated_joint_names) == JOINT_NAMES
    assert {j.name for j in tree.fixed} == {f"{leg}_foot_joint" for leg in LEG_NAMES} | {
        "imu_joint", "range_joint"}
    for k, name in enumerate(JOINT_NAMES):
        j = urdf.joint_map[name]
        jid = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, name)
        assert j.type == "revolute"
        assert (j.limit.lower, j.limit.upper) == tuple(m.jnt_range[jid])
        assert (j.limit.lower, j.limit.upper) == (robot.joint_lower[k], robot.joint_upper[k])
        assert j.limit.effort == robot.torque_limits[k]
        assert float(j.dynamics.damping) == m.dof_damping[m.jnt_dofadr[jid]]  # parsed as str


def test_urdf_inertials_are_the_mjcf_ones(urdf, mj):
    m, _ = mj
    for link, (kind, i, _) in _mj_targets(m).items():
        inertial = urdf.link_map[link].inertial
        if kind == "site":
            assert inertial is None, link  # frames without mass: the MJCF's sites
            continue
        np.testing.assert_array_equal(inertial.origin[:3, :3], np.eye(3))
        np.testing.assert_allclose(inertial.origin[:3, 3], m.body_ipos[i], atol=1e-15)
        np.testing.assert_allclose(m.body_iquat[i], (1.0, 0.0, 0.0, 0.0), atol=1e-15)
        assert inertial.mass == pytest.approx(m.body_mass[i], abs=1e-12)
        np.testing.assert_allclose(np.diag(inertial.inertia), m.body_inertia[i], atol=1e-12)
        np.testing.assert_array_equal(inertial.inertia, np.diag(np.diag(inertial.inertia)))


def test_range_link_looks_30_deg_down_along_x(urdf):
    urdf.update_cfg(dict(zip(JOINT_NAMES, np.zeros(12))))
    t = urdf.get_transform(RANGE_LINK, BASE_LINK)
    a = math.radians(30.0)
    np.testing.assert_allclose(t[:3, 0], (math.cos(a), 0.0, -math.sin(a)), atol=1e-12)
    assert t[0, 3] > 0.0  # on the front face


def test_every_link_pose_equals_mujoco_and_the_feet_kinematics(robot, urdf, mj):
    m, d = mj
    tree = robot_tree(robot)
    kin = LegKinematics(robot)
    qs = _configs(robot)
    assert np.ptp(qs, axis=0).min() > 0.5 * np.min(robot.joint_upper - robot.joint_lower)
    worst = {"urdf": 0.0, "tree": 0.0, "feet": 0.0}
    for q in qs:
        ref = _mj_poses(m, d, q)
        got = _urdf_poses(urdf, q)
        worst["urdf"] = max(worst["urdf"], _max_error(got, ref))
        worst["tree"] = max(worst["tree"], _max_error(tree.link_poses(q), ref))
        feet = np.stack([got[link_name(leg, "foot")][1] for leg in LEG_NAMES])
        worst["feet"] = max(worst["feet"], np.max(np.abs(feet - kin.foot_in_body_all(q))))
    assert max(worst.values()) < TOL, worst


def test_the_comparison_sees_a_wrong_joint(robot, urdf, mj):
    """The pose comparison above fails for a joint 1e-6 rad off, and for a missing link."""
    m, d = mj
    q = _configs(robot, n=1, seed=5)[0]
    for k in range(len(JOINT_NAMES)):
        dq = np.zeros(len(JOINT_NAMES))
        dq[k] = 1e-6
        assert _max_error(_urdf_poses(urdf, q), _mj_poses(m, d, q + dq)) > 1e-8
    ref = _mj_poses(m, d, q)
    del ref[RANGE_LINK]
    with pytest.raises(AssertionError):
        _max_error(_urdf_poses(urdf, q), ref)


def test_joint_transforms_follow_the_tree(robot):
    tree = robot_tree(robot, base_link="torso_frame")
    assert tree.base_link == "torso_frame"
    q = _configs(robot, n=1, seed=3)[0]
    moving = tree.joint_transforms(q)
    assert [(t.parent, t.child) for t in moving] == [(j.parent, j.child) for j in tree.movable]
    assert [j.name for j in tree.movable] == list(JOINT_NAMES)
    for t, j, v in zip(moving, tree.movable, q):
        assert t.translation == j.xyz
        np.testing.assert_allclose(np.linalg.norm(t.quat_wxyz), 1.0, atol=1e-15)
        axis = np.asarray(j.axis)
        rot = quat_to_matrix(t.quat_wxyz)
        np.testing.assert_allclose(rot @ axis, axis, atol=1e-15)  # a rotation about the axis
        np.testing.assert_allclose(np.trace(rot), 1.0 + 2.0 * math.cos(v), atol=1e-14)
    assert {t.child for t in tree.fixed_transforms()} == (
        {link_name(leg, "foot") for leg in LEG_NAMES} | {IMU_LINK, RANGE_LINK})
    for bad in (np.zeros(11), np.full(12, np.nan)):
        with pytest.raises(ValueError, match="12 finite numbers"):
            tree.joint_transforms(bad)
