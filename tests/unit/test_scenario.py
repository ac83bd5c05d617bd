"""Scenario files: parsing errors name the key; checks on synthetic run series."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from scalf_tools.evaluation.checks import (RunSeries, evaluate_checks, gait_sequence,
                                           return_crossings)
from scalf_tools.evaluation.criteria import flight_phases, recovery
from scalf_tools.evaluation.tables import check_table
from scalf_tools.scenario.parse import load_scenario, parse_scenario
from scalf_tools.scenario.validate import ScenarioError

ROOT = Path(__file__).resolve().parents[2]
BASE = {"name": "s", "world": "flat", "duration": 10.0}


def _sc(**kw):
    return parse_scenario(dict(BASE, **kw), "s.yaml")


def _err(match: str, **kw) -> None:
    with pytest.raises(ScenarioError, match=match):
        _sc(**kw)


def test_every_shipped_scenario_parses() -> None:
    files = sorted((ROOT / "scenarios").glob("*.yaml"))
    assert len(files) >= 7
    names = {load_scenario(f).name for f in files}
    assert {"eight_shape", "pendulum_impact", "transitions", "slope_30deg", "top_speed_trot",
            "top_speed_flying_trot", "showcase"} <= names
    for f in files:
        assert load_scenario(f).name == f.stem, f"{f}: name differs from the file name"


def test_minimal_scenario_defaults() -> None:
    sc = _sc()
    assert sc.events == [] and sc.checks == [] and sc.world_params == {}
    assert sc.sim_params() == {"world": "flat", "mode": "lockstep", "stop_after": 10.0,
                                "profile": "ideal"}


def test_events_and_sim_params() -> None:
    sc = parse_scenario({
        "name": "p", "world": "pendulum", "duration": 12,
        "world_params": {"pendulum_mass": 60, "pendulum_height": 1.4, "pendulum_x": 2.0},
        "events": [{"t": 0.5, "gait": "auto"}, {"t": 1, "cmd_vel": {"vx": 1.5, "wz": 0.1}},
                   {"t": 2, "push": {"force": [0, 900, 0], "duration": 0.3}},
                   {"t": 3, "release_pendulum": {}, "label": "go"}],
        "params": {"gait_fsm": {"auto_up_speed": 1.7}}})
    assert [e.action for e in sc.events] == ["gait", "cmd_vel", "push", "release_pendulum"]
    assert sc.events[1].value == (1.5, 0.0, 0.1)
    assert sc.events[3].describe() == "go"
    p = sc.sim_params()
    assert p["pendulum_mass"] == 60.0 and p["pendulum_x"] == 2.0
    assert p["disturbance_duration"] == 0.3
    assert sc.params["gait_fsm"] == {"auto_up_speed": 1.7}


@pytest.mark.parametrize("kw, match", [
    ({"world": "moon"}, r"'world' must be one of"),
    ({"duration": -1}, r"'duration' must be >"),
    ({"duration": "long"}, r"'duration' must be a finite number"),
    ({"speed": 3}, r"'speed': unknown key"),
    ({"world_params": {"slope_deg": 30}}, r"'world_params.slope_deg': unknown key"),
    ({"events": [{"gait": "trot"}]}, r"'events\[0\].t' is missing"),
    ({"events": [{"t": 11, "gait": "trot"}]}, r"'events\[0\].t' = 11 is not before"),
    ({"events": [{"t": 1, "gait": "gallop"}]}, r"'events\[0\].gait' must be one of"),
    ({"events": [{"t": 1}]}, r"'events\[0\]' needs exactly one of"),
    ({"events": [{"t": 1, "gait": "trot", "cmd_vel": {}}]}, r"'events\[0\]' needs exactly"),
    ({"events": [{"t": 1, "cmd_vel": {"vz": 1}}]}, r"'events\[0\].cmd_vel.vz': unknown key"),
    ({"events": [{"t": 1, "push": {"force": [1, 2]}}]}, r"'events\[0\].push.force' must be"),
    ({"events": [{"t": 1, "push": {}}]}, r"'events\[0\].push.force' is missing"),
    ({"events": [{"t": 1, "release_pendulum": {}}]}, r"needs world: pendulum"),
    ({"events": [{"t": 2, "gait": "trot"}, {"t": 1, "gait": "stand"}]},
     r"'events\[1\].t': events must be in time order"),
    ({"events": [{"t": 1, "push": {"force": [1, 0, 0], "duration": 0.1}},
                 {"t": 2, "push": {"force": [1, 0, 0], "duration": 0.2}}]},
     r"every push must have the same duration"),
    ({"checks": {"fastest": 3}}, r"'checks.fastest': unknown check"),
    ({"checks": {"min_mean_vx": {"from": 1}}}, r"'checks.min_mean_vx.limit' is missing"),
    ({"checks": {"min_mean_vx": {"limit": 1, "window": 3}}},
     r"'checks.min_mean_vx.window': unknown key"),
    ({"checks": {"min_mean_vx": {"limit": 1, "to": 30}}}, r"'checks.min_mean_vx.to' = 30"),
    ({"checks": {"no_fall": False}}, r"'checks.no_fall' must be true"),
    ({"checks": {"gait_sequence": {"limit": ["trot", "run"]}}}, r"must be a list of"),
    ({"params": {"teleop": {"x": 1}}}, r"'params.teleop': unknown key"),
    ({"name": "a b"}, r"'name' must be a word"),
])
def test_bad_scenarios_name_the_key(kw: dict, match: str) -> None:
    _err(match, **kw)


def test_missing_key_and_bad_yaml(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"'duration' is missing"):
        parse_scenario({"name": "x", "world": "flat"}, "f.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: [unclosed\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "absent.yaml")


def _series(t: np.ndarray, x=None, y=None, z=None, roll=None, vx=None, vy=None,
            gait_t=None, gait=None) -> RunSeries:
    n = len(t)
    zeros = np.zeros(n)
    pos = np.column_stack([zeros if x is None else x, zeros if y is None else y,
                           np.full(n, 0.8) if z is None else z])
    rpy = np.column_stack([zeros if roll is None else roll, zeros, zeros])
    v = np.column_stack([zeros if vx is None else vx, zeros if vy is None else vy, zeros])
    s = RunSeries(t=t, pos=pos, rpy=rpy, v_yaw=v)
    if gait is not None:
        s.gait_t, s.gait = np.asarray(gait_t, float), np.asarray(gait, int)
    return s


def test_recovery_time_from_leaving_to_reentering_the_bands() -> None:
    t = np.arange(0.0, 10.0, 0.01)
    roll = np.where((t >= 5.0) & (t < 6.0), math.radians(5.0), 0.0)
    vy = np.where((t >= 5.2) & (t < 6.5), -0.3, 0.0)
    r = recovery(_series(t, roll=roll, vy=vy), 4.8, math.radians(2.0), 0.1, 2.0)
    assert r["impact_s"] == pytest.approx(5.0)
    assert r["recovered_s"] == pytest.approx(6.5)
    assert r["recovery_time_s"] == pytest.approx(1.5)
    assert r["peak_roll_deviation_deg"] == pytest.approx(5.0)
    never = recovery(_series(t, roll=np.where(t >= 5.0, 0.2, 0.0)), 4.8, 0.03, 0.1, 2.0)
    assert never["recovery_time_s"] is None
    missed = recovery(_series(t), 4.8, math.radians(2.0), 0.1, 2.0)
    assert missed["recovery_time_s"] is None and "no impact" in missed["reason"]


def test_impact_check_needs_the_stimulus(tmp_path: Path) -> None:
    f = tmp_path / "hit.yaml"
    f.write_text("name: hit\nworld: pendulum\nduration: 10.0\nevents:\n"
                 "  - {t: 5.0, release_pendulum: {}}\n"
                 "checks:\n  min_impact_vy: {limit: 0.3, within: 1.0}\n"
                 "  max_recovery_time: {limit: 2.0}\n")
    sc = load_scenario(f)
    t = np.arange(0.0, 10.0, 0.01)
    hit = _series(t, vy=np.where((t >= 5.4) & (t < 6.0), -0.5, 0.0))
    res = {r.name: r for r in evaluate_checks(hit, sc)}
    assert res["min_impact_vy"].passed and res["min_impact_vy"].value == pytest.approx(0.5)
    assert res["max_recovery_time"].passed
    res = {r.name: r for r in evaluate_checks(_series(t), sc)}   # the bob missed
    assert not res["min_impact_vy"].passed and not res["max_recovery_time"].passed


def test_min_impact_dv_sees_a_push_in_any_direction(tmp_path) -> None:
    f = tmp_path / "push.yaml"
    f.write_text("name: push\nworld: flat\nduration: 6.0\nevents:\n"
                 "  - {t: 3.0, push: {force: [1000.0, -1000.0, 0.0]}}\n"
                 "checks:\n  min_impact_dv: {limit: 0.1, within: 1.0}\n")
    sc = load_scenario(f)
    t = np.arange(0.0, 6.0, 0.01)
    step = (t >= 3.2) & (t < 3.6)
    res = evaluate_checks(_series(t, vx=np.where(step, 0.3, 0.0),
                                  vy=np.where(step, -0.4, 0.0)), sc)
    assert res[0].passed and res[0].value == pytest.approx(0.5)
    res = evaluate_checks(_series(t, vx=np.full(len(t), 1.0)), sc)   # steady, no push felt
    assert not res[0].passed and res[0].value == pytest.approx(0.0)


def test_return_crossing_interpolates() -> None:
    t = np.linspace(0.0, 10.5, 106)
    x = np.sin(2 * np.pi * t / 10.0)          # back through 0 in +x at t = 10
    y = 0.05 * t
    cr = return_crossings(_series(t, x=x, y=y), 0.0, 5.0)
    assert len(cr) == 1 and cr[0][0] == pytest.approx(10.0, abs=0.05)
    assert cr[0][1] == pytest.approx(0.5, abs=0.01)


def test_flight_phases_and_gait_sequence() -> None:
    t = np.arange(0.0, 1.0, 0.002)
    fz = np.full((len(t), 4), 500.0)
    fz[(t >= 0.2) & (t < 0.3)] = 0.0
    fz[(t >= 0.6) & (t < 0.61)] = 0.0
    ph = flight_phases(t, fz)
    assert [round(a, 3) for a, _ in ph] == [0.2, 0.6]
    assert ph[0][1] == pytest.approx(0.1)
    s = _series(t, gait_t=[0.0, 0.1, 0.5, 0.6, 0.9], gait=[0, 1, 1, 2, 1])
    assert [g for _, g in gait_sequence(s)] == ["stand", "trot", "flying_trot", "trot"]
    assert s.gait_at(0.7) == "flying_trot" and s.gait_at(-1.0) is None


def test_evaluate_checks_pass_fail_and_unmeasurable() -> None:
    sc = _sc(checks={"min_mean_vx": {"limit": 1.0, "from": 5.0, "paper": 0.9},
                     "max_abs_roll_deg": 3.0, "no_fall": True,
                     "gait_sequence": ["trot", "flying_trot"],
                     "max_return_y_error": {"limit": 0.1, "after": 1.0},
                     "min_flight_phases": 1})
    t = np.arange(0.0, 10.0, 0.01)
    vx = np.where(t >= 5.0, 1.2, 0.0)
    z = np.where((t > 8.0) & (t < 8.5), 0.3, 0.8)   # one fall
    s = _series(t, vx=vx, z=z, roll=np.radians(np.where(t > 9, 4.0, 0.0)),
                gait_t=[0.0, 1.0], gait=[1, 1])
    res = {r.name: r for r in evaluate_checks(s, sc)}
    assert res["min_mean_vx"].passed and res["min_mean_vx"].value == pytest.approx(1.2)
    assert res["min_mean_vx"].paper == 0.9
    assert not res["max_abs_roll_deg"].passed
    assert res["max_abs_roll_deg"].value == pytest.approx(4.0)
    assert not res["no_fall"].passed and res["no_fall"].value == 1
    assert not res["gait_sequence"].passed and res["gait_sequence"].value == ["trot"]
    assert res["max_return_y_error"].value is None and not res["max_return_y_error"].passed
    assert res["min_flight_phases"].value is None   # no /foot_contacts
    table = check_table(list(res.values()))
    assert "min_mean_vx" in table and "FAIL" in table and "PASS" in table


def test_labelled_checks_of_one_kind() -> None:
    sc = _sc(checks={"gait_at:start": {"limit": "trot", "t": 1.0},
                     "gait_at:end": {"limit": "flying_trot", "t": 9.0}})
    t = np.arange(0.0, 10.0, 0.01)
    s = _series(t, gait_t=[0.0, 5.0], gait=[1, 2])
    res = evaluate_checks(s, sc)
    assert [r.name for r in res] == ["gait_at:start", "gait_at:end"]
    assert all(r.passed for r in res)
    _err(r"'checks.gait_at:x.limit' must be one of", checks={"gait_at:x": {"limit": "run"}})


def test_parameters_keep_the_type_their_node_declares() -> None:
    """An integer parameter stays an int (rough_seed:=7, not 7.0) and a double becomes a
    float even when written as an integer (imu_gyro_noise:=0.0, not 0)."""
    sc = parse_scenario({
        "name": "r", "world": "rough", "duration": 5,
        "world_params": {"rough_seed": 7, "friction": 1},
        "params": {"sim": {"seed": 3, "imu_gyro_noise": 0, "viewer": False},
                   "estimator": {"min_stance_feet_ready": 3},
                   "gait_fsm": {"auto_up_speed": 2, "initial_request": "trot"}}}, "r.yaml")
    p = sc.sim_params()
    assert p["rough_seed"] == 7 and type(p["rough_seed"]) is int
    assert p["friction"] == 1.0 and type(p["friction"]) is float
    assert type(p["seed"]) is int and type(p["imu_gyro_noise"]) is float
    assert p["viewer"] is False
    assert type(sc.params["estimator"]["min_stance_feet_ready"]) is int
    assert type(sc.params["gait_fsm"]["auto_up_speed"]) is float
    assert sc.params["gait_fsm"]["initial_request"] == "trot"


@pytest.mark.parametrize("kw, match", [
    ({"world": "rough", "world_params": {"rough_seed": 7.5}},
     r"^s\.yaml: 'world_params\.rough_seed' must be an integer"),
    ({"world": "rough", "world_params": {"rough_seed": True}},
     r"^s\.yaml: 'world_params\.rough_seed' must be an integer"),
    ({"world": "rough", "world_params": {"friction": True}},
     r"^s\.yaml: 'world_params\.friction' must be a finite number"),
    ({"params": {"sim": {"seed": 1.0}}}, r"^s\.yaml: 'params\.sim\.seed' must be an integer"),
    ({"params": {"sim": {"fault_contact_foot": False}}},
     r"^s\.yaml: 'params\.sim\.fault_contact_foot' must be an integer"),
    ({"params": {"vmc": {"lockstep_inputs": 1}}},
     r"^s\.yaml: 'params\.vmc\.lockstep_inputs' must be true or false"),
    ({"params": {"gait_fsm": {"auto_up_speed": "fast"}}},
     r"^s\.yaml: 'params\.gait_fsm\.auto_up_speed' must be a finite number"),
    ({"params": {"gait_fsm": {"initial_request": 2}}},
     r"^s\.yaml: 'params\.gait_fsm\.initial_request' must be a string"),
    ({"params": {"planner": {"swing_hieght": 0.1}}},
     r"^s\.yaml: 'params\.planner\.swing_hieght': node 'planner' declares no such parameter"),
    ({"params": {"estimator": {"gyro_bias": [0, 0, 0]}}},
     r"^s\.yaml: 'params\.estimator\.gyro_bias' must be a scalar"),
])
def test_parameter_types_are_checked_when_the_file_is_loaded(kw: dict, match: str) -> None:
    _err(match, **kw)


def test_declared_params_agree_with_the_nodes() -> None:
    """The parameter types read from the node sources and config files (without importing
    the nodes) are the ones the nodes declare."""
    import dataclasses

    pytest.importorskip("rclpy")
    from scalf_estimator import estimator_node
    from scalf_estimator.estimator_config import EstimatorConfig
    from scalf_gait_fsm import gait_fsm_node
    from scalf_gait_fsm.gait_config import GaitFsmConfig
    from scalf_gait_fsm.terrain_ahead import TerrainAheadConfig
    from scalf_planner.planner_core import PlannerConfig
    from scalf_sim import sim_node
    from scalf_tools.scenario.params import declared_params
    from scalf_vmc import vmc_node

    def types(params: list) -> dict[str, type]:
        return {p.name: type(p.default) for p in params}

    def fields(cls: type) -> dict[str, type]:
        out = {}
        for f in dataclasses.fields(cls):
            d = f.default if f.default is not dataclasses.MISSING else f.default_factory()
            out[f.name] = list if isinstance(d, tuple) else type(d)
        return out

    def got(node: str) -> dict[str, type]:
        return {k: type(v) for k, v in declared_params(node).items()}

    from scalf_sim.profile import param_specs

    profile = {name: type(default) for name, default, *_ in param_specs()}
    assert profile and got("sim") == types(sim_node.PARAMS) | profile
    assert got("estimator") == types(estimator_node.NODE_PARAMS) | fields(EstimatorConfig)
    assert got("gait_fsm") == (types(gait_fsm_node.NODE_PARAMS) | fields(GaitFsmConfig)
                               | fields(TerrainAheadConfig))
    assert got("planner") == {"robot_params_file": str} | fields(PlannerConfig)
    vmc = got("vmc")
    assert types(vmc_node.NODE_PARAMS).items() <= vmc.items()
    assert vmc["vmc.torso.k_x"] is float and vmc["vmc.qp_frame"] is str


def test_profile_key(tmp_path: Path) -> None:
    """`profile:` picks the sim's profile; a bad name or a profile under params.sim is
    refused, naming the key."""
    f = tmp_path / "p.yaml"
    f.write_text("name: p\nworld: flat\nduration: 1.0\nprofile: realistic\n", encoding="utf-8")
    assert load_scenario(f).sim_params()["profile"] == "realistic"
    f.write_text("name: p\nworld: flat\nduration: 1.0\nprofile: perfect\n", encoding="utf-8")
    with pytest.raises(ScenarioError, match="'profile' must be one of ideal, realistic"):
        load_scenario(f)
    f.write_text("name: p\nworld: flat\nduration: 1.0\nparams: {sim: {profile: ideal}}\n",
                 encoding="utf-8")
    with pytest.raises(ScenarioError, match="params.sim.profile"):
        load_scenario(f)


def test_max_abs_mean_vy_takes_the_sideslip_of_the_window() -> None:
    """A turn that slips outward at -0.2 m/s fails 0.05 m/s; the straight part passes."""
    sc = _sc(checks={"max_abs_mean_vy:turn": {"limit": 0.05, "from": 5.0},
                     "max_abs_mean_vy:straight": {"limit": 0.05, "to": 4.0}})
    t = np.arange(0.0, 10.0, 0.01)
    s = _series(t, vx=np.full_like(t, 2.5), vy=np.where(t >= 5.0, -0.2, 0.01))
    res = {r.name: r for r in evaluate_checks(s, sc)}
    assert not res["max_abs_mean_vy:turn"].passed
    assert res["max_abs_mean_vy:turn"].value == pytest.approx(0.2)
    assert res["max_abs_mean_vy:straight"].passed
    assert res["max_abs_mean_vy:straight"].value == pytest.approx(0.01)
