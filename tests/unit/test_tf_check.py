"""The bag /tf check (`scalf_tools.evaluation.tf_check`) on synthetic bags: a right one
passes, and a foot off by 10 um, a pose off /odom or a tick without /tf fails."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from harness import ROOT
from scalf_description.kinematics import LegKinematics
from scalf_description.params import JOINT_NAMES, LEG_NAMES, load_robot_params
from scalf_tools.bag import BagWriter, make_qos
from scalf_tools.bag.typesupport import TypeRegistry, share_dirs
from scalf_tools.evaluation.tf_check import check_bag, compose, main

TF, ODOM, JS = "tf2_msgs/msg/TFMessage", "nav_msgs/msg/Odometry", "sensor_msgs/msg/JointState"
MS = 1_000_000
TICKS = 20


@pytest.fixture(scope="module")
def reg() -> TypeRegistry:
    return TypeRegistry(dirs=[ROOT / "src", *share_dirs()])


def _header(T, ns: int, frame: str):
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9),
        frame_id=frame)


def _ts(T, ns: int, parent: str, child: str, p, q):
    return T["geometry_msgs/msg/TransformStamped"](
        header=_header(T, ns, parent), child_frame_id=child,
        transform=T["geometry_msgs/msg/Transform"](
            translation=T["geometry_msgs/msg/Vector3"](x=p[0], y=p[1], z=p[2]),
            rotation=T["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])))


def _write(reg: TypeRegistry, path: Path, foot_offset: float = 0.0, odom_offset: float = 0.0,
           drop_tf_ticks: range = range(0), legless_tf_tick: int | None = None) -> None:
    """A bag of TICKS ticks: /joint_states, /odom, and /tf with odom -> base_link and a
    two-link chain base_link -> <leg>_knee_frame (moving) -> <leg>_foot (static); no /tf at
    the ticks `drop_tf_ticks`, only odom -> base_link at `legless_tf_tick`."""
    T = reg.store.types
    robot = load_robot_params()
    kin = LegKinematics(robot)
    rng = np.random.default_rng(3)
    w = BagWriter(path)
    for topic, typ in (("/tf", TF), ("/tf_static", TF), ("/odom", ODOM), ("/joint_states", JS)):
        w.add_topic(topic, typ, *reg.definition(typ), [make_qos("reliable", "volatile")])
    split = np.array([0.1, -0.05, 0.02])  # the static knee_frame -> foot part [m]
    w.write("/tf_static", 0, bytes(reg.store.serialize_cdr(T[TF](transforms=[
        _ts(T, 0, f"{leg}_knee_frame", f"{leg}_foot", split, (0, 0, 0, 1))
        for leg in LEG_NAMES]), TF)))
    for k in range(TICKS):
        ns = k * 2 * MS
        q = np.asarray(robot.home_q, dtype=float).reshape(-1) + rng.normal(0, 0.05, 12)
        feet = kin.foot_in_body_all(q)
        pos = np.array([0.01 * k, 0.0, 0.6])
        yaw = 0.01 * k
        quat = np.array([0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)])
        js = T[JS](header=_header(T, ns, ""), name=list(JOINT_NAMES), position=q,
                   velocity=np.zeros(12), effort=np.zeros(12))
        w.write("/joint_states", ns, bytes(reg.store.serialize_cdr(js, JS)))
        pose = T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=pos[0] + odom_offset, y=pos[1], z=pos[2]),
            orientation=T["geometry_msgs/msg/Quaternion"](x=quat[0], y=quat[1], z=quat[2],
                                                          w=quat[3]))
        twist = T["geometry_msgs/msg/Twist"](linear=T["geometry_msgs/msg/Vector3"](x=0, y=0, z=0),
                                             angular=T["geometry_msgs/msg/Vector3"](x=0, y=0, z=0))
        od = T[ODOM](header=_header(T, ns, "odom"), child_frame_id="base_link",
                     pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose,
                                                                    covariance=np.zeros(36)),
                     twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=twist,
                                                                      covariance=np.zeros(36)))
        w.write("/odom", ns, bytes(reg.store.serialize_cdr(od, ODOM)))
        if k in drop_tf_ticks:
            continue
        tfs = [_ts(T, ns, "odom", "base_link", pos, quat)]
        for i, leg in enumerate(LEG_NAMES if k != legless_tf_tick else ()):
            rot = np.array([np.sin(0.2 * i), 0.0, 0.0, np.cos(0.2 * i)])  # about x
            # knee_frame pose in base_link such that knee_frame * split = the kinematics foot
            target = feet[i] + (np.array([foot_offset, 0, 0]) if i == 2 else 0.0)
            p = target - compose((np.zeros(3), rot), (split, np.array([0, 0, 0, 1.0])))[0]
            tfs.append(_ts(T, ns, "base_link", f"{leg}_knee_frame", p, rot))
        w.write("/tf", ns, bytes(reg.store.serialize_cdr(T[TF](transforms=tfs), TF)))
    w.close()


def test_a_consistent_bag_passes(reg: TypeRegistry, tmp_path: Path) -> None:
    _write(reg, tmp_path / "ok")
    rep = check_bag(tmp_path / "ok")
    assert rep.passed, rep.failures
    assert rep.ticks == rep.estimate_ticks == TICKS and rep.unresolved == 0
    assert rep.max_gap_s == pytest.approx(0.002)
    assert rep.max_foot_error_m < 1e-9 and rep.max_odom_error_m < 1e-12


def test_ticks_without_tf_are_skipped_up_to_max_gap(reg: TypeRegistry, tmp_path: Path,
                                                    capsys) -> None:
    """/tf at a lower rate than the estimate (the state publisher's publish_frequency):
    the ticks without it are not checked, until a gap is longer than max_gap."""
    _write(reg, tmp_path / "gap", drop_tf_ticks=range(5, 12))  # ticks 4 -> 12: 16 ms
    rep = check_bag(tmp_path / "gap", max_gap=0.02)
    assert rep.passed, rep.failures
    assert (rep.ticks, rep.estimate_ticks) == (TICKS - 7, TICKS)
    assert rep.max_gap_s == pytest.approx(0.016)
    rep = check_bag(tmp_path / "gap", max_gap=0.01)
    assert not rep.passed and rep.failing_ticks == 0
    assert rep.failures == ["no /tf of odom -> base_link from t = 0.008 s to 0.024 s "
                            "(0.016 s > max_gap 0.01 s)"]
    assert main([str(tmp_path / "gap"), "--max-gap", "0.01"]) == 1
    assert "tf_check: FAILED" in capsys.readouterr().out


@pytest.mark.parametrize("kind", ["foot", "odom", "legless"])
def test_a_wrong_or_missing_transform_fails(reg: TypeRegistry, tmp_path: Path,
                                            kind: str, capsys) -> None:
    args = {"foot": {"foot_offset": 1e-5}, "odom": {"odom_offset": 1e-5},
            "legless": {"legless_tf_tick": 7}}[kind]
    _write(reg, tmp_path / kind, **args)
    rep = check_bag(tmp_path / kind)
    assert not rep.passed
    if kind == "foot":
        assert rep.failing_ticks == TICKS and 0.9e-5 < rep.max_foot_error_m < 1.1e-5
        assert "rh_foot differs from the leg kinematics" in rep.failures[0]
    elif kind == "odom":
        assert rep.failing_ticks == TICKS and "differs from /odom" in rep.failures[0]
    else:
        assert rep.failing_ticks == 1 and rep.unresolved == 1
        assert rep.failures == ["t = 0.014 s: no transform to 'rf_knee_frame' at 0.014 s"]
    assert main([str(tmp_path / kind)]) == 1
    assert "tf_check: FAILED" in capsys.readouterr().out


def test_a_bag_without_tf_exits_2(reg: TypeRegistry, tmp_path: Path, capsys) -> None:
    w = BagWriter(tmp_path / "empty")
    w.add_topic("/odom", ODOM, *reg.definition(ODOM), [make_qos("reliable", "volatile")])
    w.close()
    assert main([str(tmp_path / "empty")]) == 2
    assert "the bag has no /tf" in capsys.readouterr().err


def test_compose_rotates_as_the_rotation_matrix() -> None:
    """compose() (x, y, z, w) against the URDF builder's matrix of the same quaternion, for
    random rotations and vectors: translation R a.t + ... and the product's rotation."""
    from scalf_description.urdf import quat_to_matrix

    rng = np.random.default_rng(3)
    for _ in range(200):
        qa, qb = (q / np.linalg.norm(q) for q in rng.normal(size=(2, 4)))
        ta, tb = rng.normal(size=(2, 3))
        t, q = compose((ta, qa), (tb, qb))
        ra = quat_to_matrix((qa[3], *qa[:3]))
        assert np.allclose(t, ta + ra @ tb, atol=1e-12)
        assert np.allclose(quat_to_matrix((q[3], *q[:3])), ra @ quat_to_matrix((qb[3], *qb[:3])),
                           atol=1e-12)
