"""scalf_description.config_loader: the one loader of the cores' config dataclasses and of
their parameter files, and the cores' loaders through it."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import pytest
import yaml

from scalf_description.config_loader import (
    config_from_mapping,
    params_section,
    read_params_file,
)
from scalf_description.state_publisher_core import (
    StatePublisherConfig, load_state_publisher_config)
from scalf_estimator.estimator_config import (
    EstimatorConfig, default_config_path, load_estimator_config, load_estimator_node_params)
from scalf_gait_fsm.gait_config import GaitFsmConfig, load_gait_fsm_config
from scalf_gait_fsm.terrain_ahead import TerrainAheadConfig, load_terrain_ahead_config
from scalf_planner.planner_core import PlannerConfig, load_planner_config
from scalf_sim import profile as sim_profile
from scalf_sim.sim_params import load_sim_node_params
from scalf_vmc.vmc_core import (
    VmcGains, default_vmc_yaml, load_vmc_gains, load_vmc_node_params, vmc_gains_from_dict)

SRC = Path(__file__).resolve().parents[2] / "src"


@dataclass(frozen=True)
class Inner:
    k: float = 1.0
    n: int = 2


@dataclass
class Demo:
    x: float = 0.5
    count: int = 3
    flag: bool = False
    name: str = "a"
    vec: tuple[float, ...] = (0.0, 0.0, 0.0)
    inner: Inner = field(default_factory=lambda: Inner(k=7.0))

    def validate(self) -> None:
        if self.x < 0.0:
            raise ValueError("Demo: x must be >= 0")


# --------------------------------------------------------------------------- types


def test_values_are_checked_and_converted_by_the_field_type() -> None:
    cfg = config_from_mapping(Demo, {"x": 2, "count": 4.0, "flag": True, "name": "b",
                                     "vec": [1, 2.5, 3], "inner": {"n": 5}})
    assert cfg == Demo(x=2.0, count=4, flag=True, name="b", vec=(1.0, 2.5, 3.0),
                       inner=Inner(k=7.0, n=5))
    assert type(cfg.x) is float and type(cfg.count) is int and type(cfg.vec) is tuple
    # nested fields not given keep the default factory's values, not the class defaults
    assert config_from_mapping(Demo, {}).inner == Inner(k=7.0)
    # to_float False: a float field's int stays an int (EstimatorConfig, StatePublisherConfig)
    assert type(config_from_mapping(Demo, {"x": 2}, to_float=False).x) is int


@pytest.mark.parametrize("values, message", [
    ({"x": True}, "Demo: x must be a number, got True"),
    ({"x": "1"}, "Demo: x must be a number, got '1'"),
    ({"count": 2.5}, "Demo: count must be an integer, got 2.5"),
    ({"count": False}, "Demo: count must be an integer, got False"),
    ({"flag": 1}, "Demo: flag must be a bool, got 1"),
    ({"name": 3}, "Demo: name must be a string, got 3"),
    ({"vec": [1, 2]}, r"Demo: vec must be a list of 3 numbers, got \[1, 2\]"),
    ({"vec": [1, True, 2]}, "Demo: vec must be a list of 3 numbers"),
    ({"vec": 1.0}, "Demo: vec must be a list of 3 numbers"),
    ({"inner": 1.0}, "Demo: inner must be a mapping, got 1.0"),
    ({"inner": {"k": None}}, "Demo: inner.k must be a number, got None"),
])
def test_wrong_types_are_refused_naming_the_key(values: dict, message: str) -> None:
    with pytest.raises(ValueError, match=f"^{message}"):
        config_from_mapping(Demo, values)


def test_a_bool_is_not_a_number_in_any_core() -> None:
    for build, key in ((GaitFsmConfig.from_mapping, "gravity"),
                       (PlannerConfig.from_mapping, "k_xv"),
                       (TerrainAheadConfig.from_mapping, "range_max"),
                       (EstimatorConfig.from_dict, "accel_noise"),
                       (StatePublisherConfig.from_mapping, "publish_frequency")):
        with pytest.raises(ValueError, match=f"{key} must be a number, got True"):
            build({key: True})
    with pytest.raises(ValueError, match="vmc.torso.k_x must be a number, got True"):
        vmc_gains_from_dict({"vmc": {"torso": {"k_x": True}}})


def test_nan_is_refused_where_the_configs_refuse_it() -> None:
    for build, key in ((GaitFsmConfig.from_mapping, "gravity"),
                       (PlannerConfig.from_mapping, "k_xv"),
                       (TerrainAheadConfig.from_mapping, "range_max"),
                       (StatePublisherConfig.from_mapping, "publish_frequency")):
        with pytest.raises(ValueError, match=key):
            build({key: math.nan})
    with pytest.raises(ValueError, match="torso.k_x must be finite"):
        vmc_gains_from_dict({"vmc": {"torso": {"k_x": math.nan}}})


# --------------------------------------------------------------------------- keys, validate


def test_unknown_keys_are_listed_sorted_unless_ignored() -> None:
    with pytest.raises(ValueError, match=r"^Demo: unknown parameters \['b', 'z'\]$"):
        config_from_mapping(Demo, {"z": 1, "x": 1.0, "b": 2})
    assert config_from_mapping(Demo, {"use_sim_time": True, "x": 1.0},
                               ignore={"use_sim_time"}) == Demo(x=1.0)
    with pytest.raises(ValueError, match=r"^file\.yaml: unknown parameters \['p\.inner\.q'\]"):
        config_from_mapping(Demo, {"inner": {"q": 1}}, label="file.yaml", prefix="p.")
    with pytest.raises(ValueError, match="^Demo: expected a mapping, got list"):
        config_from_mapping(Demo, [1])


def test_each_core_keeps_its_ignored_keys() -> None:
    assert GaitFsmConfig.from_mapping({"use_sim_time": True, "range_pitch": 0.4}) \
        == GaitFsmConfig()
    assert TerrainAheadConfig.from_mapping({"use_sim_time": True, "psi_limp": 0.1}) \
        == TerrainAheadConfig()
    assert PlannerConfig.from_mapping({"use_sim_time": True, "robot_params_file": "x"}) \
        == PlannerConfig()
    for build in (EstimatorConfig.from_dict, StatePublisherConfig.from_mapping):
        with pytest.raises(ValueError, match=r"unknown parameters \['use_sim_time'\]"):
            build({"use_sim_time": True})
    with pytest.raises(ValueError, match=r"unknown parameters \['vmc.use_sim_time'\]"):
        vmc_gains_from_dict({"use_sim_time": True})


def test_validate_runs_unless_check_is_false() -> None:
    with pytest.raises(ValueError, match="x must be >= 0"):
        config_from_mapping(Demo, {"x": -1.0})
    assert config_from_mapping(Demo, {"x": -1.0}, check=False).x == -1.0


def test_ints_become_floats_where_they_did_and_stay_ints_elsewhere() -> None:
    assert type(GaitFsmConfig.from_mapping({"gravity": 10}).gravity) is float
    assert type(PlannerConfig.from_mapping({"swing_height": 0}).swing_height) is float
    assert type(TerrainAheadConfig.from_mapping({"range_max": 9}).range_max) is float
    est = EstimatorConfig.from_dict({"accel_noise": 1, "min_stance_feet_ready": 3,
                                     "gyro_bias": [1, 0, 0]})
    assert (type(est.accel_noise), type(est.min_stance_feet_ready)) == (int, int)
    assert est.gyro_bias == (1.0, 0.0, 0.0) and type(est.gyro_bias[0]) is float
    assert type(StatePublisherConfig.from_mapping({"publish_frequency": 20})
                .publish_frequency) is int
    g = vmc_gains_from_dict({"vmc": {"qp": {"max_iter": 50.0, "mu": 1}, "torso": {"k_x": 5}}})
    assert (type(g.qp.max_iter), type(g.qp.mu), type(g.torso.k_x)) == (int, float, float)


# --------------------------------------------------------------------------- files


def test_params_section_layouts() -> None:
    flat = {"x": 1.0}
    assert params_section(flat) is flat
    assert params_section({"/**": {"ros__parameters": flat}}) is flat
    assert params_section({"ros__parameters": flat}) is flat
    assert params_section({"/**": flat}) is flat
    # a named node: only where the loader takes any node (nodes=None), else not unwrapped
    named = {"estimator": {"ros__parameters": flat}}
    assert params_section(named, None) is flat
    assert params_section(named) is named
    assert params_section({"/vmc": {"ros__parameters": flat}}, ("/**", "/vmc")) is flat
    with pytest.raises(ValueError, match="^f.yaml: no ros__parameters section"):
        params_section(flat, None, where="f.yaml", required=True)
    with pytest.raises(ValueError, match="ros__parameters must be a mapping"):
        params_section({"/**": {"ros__parameters": None}})
    with pytest.raises(ValueError, match="expected a mapping"):
        params_section([1, 2])


def test_read_params_file(tmp_path: Path) -> None:
    default = tmp_path / "default.yaml"
    default.write_text("/**:\n  ros__parameters:\n    x: 2\n")
    for path in (None, "", default, str(default)):
        p, data = read_params_file(path, lambda: default)
        assert p == default and data == {"/**": {"ros__parameters": {"x": 2}}}
    with pytest.raises(FileNotFoundError, match="^VMC parameter file not found: .*nope.yaml"):
        read_params_file(tmp_path / "nope.yaml", lambda: default, "VMC parameter file")
    bad = tmp_path / "bad.yaml"
    bad.write_text("x: [1, 2\n")
    with pytest.raises(ValueError, match="bad.yaml: not valid YAML"):
        read_params_file(bad, lambda: default)
    bad.write_text("- 1\n- 2\n")
    with pytest.raises(ValueError, match=r"bad.yaml: expected a mapping '/\*\*: ros__param"):
        read_params_file(bad, lambda: default)


def test_every_loader_reads_the_params_file_layout(tmp_path: Path) -> None:
    """Each core's file loader on a copy of its package's file, changed in one value."""
    cases = [
        ("scalf_gait_fsm/config/gait_fsm.yaml", load_gait_fsm_config, "gravity", 9.8,
         lambda c: c.gravity),
        ("scalf_gait_fsm/config/gait_fsm.yaml", load_terrain_ahead_config, "range_max", 9.0,
         lambda c: c.range_max),
        ("scalf_planner/config/planner.yaml", load_planner_config, "k_xv", 0.3,
         lambda c: c.k_xv),
        ("scalf_estimator/config/estimator.yaml", load_estimator_config, "dt_max", 0.1,
         lambda c: c.dt_max),
        ("scalf_description/config/state_publisher.yaml", load_state_publisher_config,
         "publish_frequency", 25.0, lambda c: c.publish_frequency),
    ]
    for rel, load, key, value, get in cases:
        doc = yaml.safe_load((SRC / rel).read_text())
        doc["/**"]["ros__parameters"][key] = value
        path = tmp_path / Path(rel).name
        path.write_text(yaml.safe_dump(doc))
        assert get(load(path)) == value, rel
    doc = yaml.safe_load((SRC / "scalf_vmc/config/vmc.yaml").read_text())
    doc["/**"]["ros__parameters"]["vmc"]["qp"]["mu"] = 0.5
    path = tmp_path / "vmc.yaml"
    path.write_text(yaml.safe_dump(doc))
    assert load_vmc_gains(path) == vmc_gains_from_dict({"vmc": {"qp": {"mu": 0.5}}})
    assert load_vmc_gains(path) != VmcGains()
    # the estimator takes its parameters under any node name, the others under /** only
    doc = {"estimator": {"ros__parameters": {"dt_max": 0.1}}}
    path.write_text(yaml.safe_dump(doc))
    assert load_estimator_config(path) == EstimatorConfig(dt_max=0.1)
    with pytest.raises(ValueError, match=r"unknown parameters \['estimator'\]"):
        load_planner_config(path)
    path.write_text(yaml.safe_dump({"dt_max": 0.1}))
    with pytest.raises(ValueError, match="no ros__parameters section"):
        load_estimator_config(path)


def test_the_nodes_own_parameters_are_read_from_their_files(tmp_path: Path) -> None:
    """EstimatorNodeParams, VmcNodeParams and SimNodeParams from a copy of the package's file
    changed in one value; a missing one is named."""
    for rel, load, key, value in (
            ("scalf_estimator/config/estimator.yaml", load_estimator_node_params,
             "trust_force_low", 40.0),
            ("scalf_vmc/config/vmc.yaml", load_vmc_node_params, "standup_time", 0.5),
            ("scalf_sim/config/sim.yaml", load_sim_node_params, "spawn_drop", 0.05)):
        doc = yaml.safe_load((SRC / rel).read_text())
        doc["/**"]["ros__parameters"][key] = value
        path = tmp_path / Path(rel).name
        path.write_text(yaml.safe_dump(doc))
        assert getattr(load(path), key) == value, rel
        del doc["/**"]["ros__parameters"][key]
        path.write_text(yaml.safe_dump(doc))
        with pytest.raises(ValueError, match=rf"missing parameters \['{key}'\]"):
            load(path)


def test_the_nodes_own_parameters_in_their_files_are_what_the_nodes_declare() -> None:
    """The estimator's and the VMC's own parameters and the sim's that the harness takes, in
    the installed files, equal the nodes' declared defaults, in value and type (a double
    parameter given 30 is refused by ROS)."""
    import dataclasses

    pytest.importorskip("rclpy")
    from scalf_estimator import estimator_node
    from scalf_sim import sim_node
    from scalf_vmc import vmc_node

    for declared_params, params, file in (
            (estimator_node.NODE_PARAMS, load_estimator_node_params(), default_config_path()),
            (vmc_node.NODE_PARAMS, load_vmc_node_params(), default_vmc_yaml()),
            (sim_node.PARAMS, load_sim_node_params(), sim_profile.default_config_path())):
        declared = {p.name: p.default for p in declared_params}
        raw = params_section(read_params_file(file, lambda: file)[1])
        for f in dataclasses.fields(params):
            want = declared[f.name]
            assert raw[f.name] == want and type(raw[f.name]) is type(want), f.name
            assert getattr(params, f.name) == want, f.name
