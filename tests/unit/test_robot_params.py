"""The robot parameter file and its loader."""
import copy

import numpy as np
import pytest
import yaml
from scalf_description.params import (
    G1,
    G2,
    JOINT_NAMES,
    LEG_NAMES,
    default_robot_yaml,
    load_robot_params,
    robot_params_from_dict,
)


@pytest.fixture(scope="module")
def raw():
    with default_robot_yaml().open() as f:
        return yaml.safe_load(f)


def test_default_file_loads_and_matches_paper():
    p = load_robot_params()
    assert p.source == default_robot_yaml()
    assert LEG_NAMES == ("rf", "lf", "rh", "lh")
    assert len(JOINT_NAMES) == 12 and JOINT_NAMES[3] == "lf_hip_roll"
    assert set(G1) == {1, 2} and set(G2) == {0, 3}
    assert (p.l0, p.l1, p.l2) == (0.045, 0.4509, 0.4048)          # paper §2.1
    assert (p.stand_height, p.leg_stand_z) == (0.81, -0.71)         # Table 1
    assert 280.0 <= p.total_mass <= 320.0                           # "about 300 kg"
    assert p.leg_mass < p.torso_mass / 15.0                         # §2.3.1
    assert p.hip_positions.shape == (4, 3)
    # right legs at -y, left at +y, front at +x; symmetric layout
    assert np.all(np.sign(p.hip_positions[:, 1]) == p.side_sign)
    assert np.all(p.hip_positions[:2, 0] > 0) and np.all(p.hip_positions[2:, 0] < 0)
    for arr in (p.torque_limits, p.joint_lower, p.joint_upper, p.home_q):
        assert arr.shape == (12,)
        with pytest.raises(ValueError):
            arr[0] = 1.0  # read-only
    assert np.all(p.joint_lower < p.home_q) and np.all(p.home_q < p.joint_upper)
    assert np.all(p.torque_limits > 0)


def test_file_is_valid_ros2_params(raw):
    """ROS 2 parameters: no nested lists, homogeneous arrays."""
    assert list(raw) == ["/**"] and list(raw["/**"]) == ["ros__parameters"]

    def walk(node, key):
        if isinstance(node, dict):
            for k, v in node.items():
                walk(v, f"{key}.{k}")
        elif isinstance(node, list):
            assert node, key
            assert len({type(x) for x in node}) == 1, f"mixed types in {key}"
            assert not isinstance(node[0], (list, dict)), f"nested list in {key}"

    walk(raw["/**"]["ros__parameters"], "")


def test_missing_file():
    with pytest.raises(FileNotFoundError, match="nope.yaml"):
        load_robot_params("/nonexistent/nope.yaml")


def test_missing_and_malformed_keys(raw, tmp_path):
    bad = copy.deepcopy(raw)
    del bad["/**"]["ros__parameters"]["robot"]["torque_limits"]["knee"]
    path = tmp_path / "robot.yaml"
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match=r"robot\.yaml.*robot\.torque_limits\.knee"):
        load_robot_params(path)

    bad = copy.deepcopy(raw)
    bad["/**"]["ros__parameters"]["robot"]["hip_positions"]["lf"] = [0.5, 0.3]
    path.write_text(yaml.safe_dump(bad))
    with pytest.raises(ValueError, match=r"hip_positions\.lf"):
        load_robot_params(path)

    path.write_text("robot: [1, 2\n")
    with pytest.raises(ValueError, match="YAML"):
        load_robot_params(path)

    path.write_text(yaml.safe_dump({"robot": {}}))
    with pytest.raises(ValueError, match="ros__parameters"):
        load_robot_params(path)


def test_consistency_checks(raw):
    robot = raw["/**"]["ros__parameters"]["robot"]
    bad = copy.deepcopy(robot)
    bad["home_q"][2] += 0.01
    with pytest.raises(ValueError, match="home_q"):
        robot_params_from_dict(bad)
    bad = copy.deepcopy(robot)
    bad["stand_height"] = 0.9           # torso would not stand at H_s with these hips
    with pytest.raises(ValueError, match="hip_positions"):
        robot_params_from_dict(bad)
    bad = copy.deepcopy(robot)
    bad["leg_links"]["thigh"]["mass"] = 20.0
    with pytest.raises(ValueError, match="1/15|torso/15"):
        robot_params_from_dict(bad)
    bad = copy.deepcopy(robot)
    bad["knee_sign"] = [1, 0, 1, 1]
    with pytest.raises(ValueError, match="knee_sign"):
        robot_params_from_dict(bad)
    # the whole file mapping is accepted too
    p = robot_params_from_dict(raw)
    np.testing.assert_array_equal(p.home_q, load_robot_params().home_q)
