"""Scenario files in the in-process harness (`scalf_tools.scenario.inprocess_run`): event
timing, pushes, parameters that reach the cores or are refused, and one short run end to end
(about 6 s of sim time in all, a few seconds of wall time)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from scalf_tools.scenario import inprocess_run
from scalf_tools.scenario.inprocess_run import run_scenario_inprocess
from scalf_tools.scenario.inprocess_setup import InProcessUnsupported, build_setup
from scalf_tools.scenario.parse import parse_scenario
from scalf_tools.scenario.validate import ScenarioError

TINY = """name: tiny_trot
world: flat
duration: 3.0
events:
  - {t: 0.5, gait: trot, label: trot in place}
  - {t: 1.0, cmd_vel: {vx: 0.3}}
checks:
  no_fall: true
  gait_sequence: {limit: [stand, trot]}
  min_mean_vx: {limit: 0.1, from: 2.0}
"""


def _sc(**kw: Any):
    return parse_scenario({"name": "t", "world": "flat", "duration": 1.0, **kw}, "t.yaml")


def _spy_fsm(monkeypatch: pytest.MonkeyPatch) -> list[tuple[float, Any, Any]]:
    """Record (t, request, cmd_vel) of every GaitFsm.step of the runner's harness."""
    calls: list[tuple[float, Any, Any]] = []
    real = inprocess_run.build_harness

    def build(setup: Any) -> Any:
        h = real(setup)
        step = h.fsm.step

        def spy(t, dt, contacts, request, cmd, odom):  # noqa: ANN001 - GaitFsm.step's
            calls.append((t, request, tuple(cmd)))
            return step(t, dt, contacts, request, cmd, odom)
        h.fsm.step = spy
        return h
    monkeypatch.setattr(inprocess_run, "build_harness", build)
    return calls


def test_events_reach_the_fsm_at_the_first_tick_at_or_after_t(monkeypatch) -> None:
    calls = _spy_fsm(monkeypatch)
    sc = _sc(duration=1.1, events=[{"t": 0.5, "gait": "trot"},
                                   {"t": 1.0, "cmd_vel": {"vx": 0.3, "wz": 0.1}}])
    r = run_scenario_inprocess(sc)
    t = np.array([c[0] for c in calls])
    assert t[0] < 0.2 and np.allclose(np.diff(t), 0.002)    # stepped every tick from early on
    cmd_on = [c[0] for c in calls if c[2] == (0.3, 0.0, 0.1)]
    assert cmd_on and cmd_on[0] == pytest.approx(1.0, abs=1e-12)
    assert all(c[2] == (0.0, 0.0, 0.0) for c in calls if c[0] < 1.0 - 1e-9)
    trot = [c[0] for c in calls if c[1] == "trot"]
    assert trot[0] == pytest.approx(0.5, abs=1e-12)
    # each request reaches the FSM once, when it changes (the node passes each /gait_request
    # message once; the FSM keeps the last)
    assert calls[0][1] == "stand" and len(trot) == 1
    assert all(c[1] is None for c in calls[1:] if c[0] < 0.5 - 1e-9)
    assert [e["applied_at"] for e in r.run["events"]] == pytest.approx([0.5, 1.0])


def test_a_push_event_pushes_the_torso_from_its_tick() -> None:
    quiet = run_scenario_inprocess(_sc(), keep_logs=True)
    push = {"t": 0.5, "push": {"force": [0.0, 3000.0, 0.0], "torque": [0.0, 0.0, 500.0]}}
    pushed = run_scenario_inprocess(_sc(events=[push]), keep_logs=True)
    t = np.array([lg.t for lg in quiet.logs])
    vy = [np.array([lg.gt_vel_world[1] for lg in r.logs]) for r in (quiet, pushed)]
    wz = [np.array([lg.gt_ang_vel_body[2] for lg in r.logs]) for r in (quiet, pushed)]
    before = t <= 0.5 + 1e-9     # the state logged at tick 0.5 is the one before its step
    assert np.array_equal(vy[0][before], vy[1][before])
    assert abs(vy[0]).max() < 0.01 and abs(wz[0]).max() < 0.01       # standing still
    assert vy[1][t > 0.5].max() > 1.0              # 3000 N for 0.2 s on 300 kg: +y
    assert abs(wz[1]).max() > 0.2                  # and the torque yawed it
    assert t[np.flatnonzero(np.abs(vy[1] - vy[0]) > 0)[0]] == pytest.approx(0.502)


def test_parameters_reach_the_cores() -> None:
    sc = parse_scenario({"name": "t", "world": "pendulum", "duration": 1.0,
                         "world_params": {"pendulum_x": 3.0},
                         "params": {"gait_fsm": {"auto_up_speed": 1.7},
                                    "vmc": {"vmc.torso.k_x": 1234.0, "prestart_kp": 2500.0},
                                    "estimator": {"contact_debounce_ticks": 5},
                                    "sim": {"command_timeout": 2.0}}}, "t.yaml")
    setup = build_setup(sc, seed=5)
    h = inprocess_run.build_harness(setup)
    assert h.fsm.cfg.auto_up_speed == 1.7
    assert h.vmc.gains.torso.k_x == 1234.0
    assert h.supervisor.kp == 2500.0 and h.debounce.ticks == 5
    assert h.sim.model.body("pendulum").pos[0] == pytest.approx(3.0)
    assert h.sim.seed == 5
    assert setup.ignored == {"sim.command_timeout": "commands never time out in-process"}
    default = inprocess_run.build_harness(build_setup(_sc()))
    assert default.fsm.cfg.auto_up_speed != 1.7 and default.vmc.gains.torso.k_x != 1234.0


def test_the_realistic_robot_gets_its_vmc_file_and_the_scenario_still_wins() -> None:
    """--profile realistic adds config/vmc.realistic.yaml (the torque loop) on top of
    vmc.yaml, as the ROS runner's second --params-file; the ideal robot runs without it."""
    from scalf_tools.scenario.params import profile_params

    loop = profile_params("vmc", "realistic")
    assert loop["vmc.torque_loop_gain_stance"] > 0.0          # the file sets a loop
    real = inprocess_run.build_harness(build_setup(_sc(profile="realistic")))
    assert real.vmc.gains.torque_loop_gain_stance == loop["vmc.torque_loop_gain_stance"]
    assert real.vmc.torque_loop.enabled
    ideal = inprocess_run.build_harness(build_setup(_sc()))
    assert not ideal.vmc.torque_loop.enabled and profile_params("vmc", "ideal") == {}
    from scalf_tools.inprocess import InProcessHarness

    direct = InProcessHarness(profile="realistic")           # bench scripts build it so
    assert direct.vmc.gains == real.vmc.gains
    mine = build_setup(_sc(profile="realistic",
                           params={"vmc": {"vmc.torque_loop_gain_stance": 0.5}}))
    assert mine.vmc_gains.torque_loop_gain_stance == 0.5


# The estimator's and the VMC node's own parameters that the harness applies.
OWN = ("contact_debounce_ticks", "trust_force_low", "trust_force_high", "prestart_kp",
       "prestart_kd", "fall_kp", "fall_kd", "standup_time")


def _applied(h: Any, monkeypatch: pytest.MonkeyPatch) -> dict[str, Any]:
    """The values of OWN a harness applies, read off its parts (the trust bounds from the
    contact_trust call of one tick)."""
    from scalf_tools import inprocess

    seen: list[tuple[float, float]] = []
    real = inprocess.contact_trust

    def spy(fz, contact, low, high, *args, **kw):  # noqa: ANN001, ANN002, ANN003
        seen.append((low, high))
        return real(fz, contact, low, high, *args, **kw)
    monkeypatch.setattr(inprocess, "contact_trust", spy)
    h.tick()
    monkeypatch.setattr(inprocess, "contact_trust", real)
    assert h.fall.supervisor is h.supervisor
    return {"contact_debounce_ticks": h.debounce.ticks, "trust_force_low": seen[0][0],
            "trust_force_high": seen[0][1], "prestart_kp": h.supervisor.kp,
            "prestart_kd": h.supervisor.kd, "fall_kp": h.supervisor.crouch_kp,
            "fall_kd": h.supervisor.crouch_kd, "standup_time": h.fall.standup_time}


def test_the_harness_takes_the_nodes_own_parameters_from_their_files(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The default harness applies the contact debounce and trust bounds of the installed
    config/estimator.yaml and the stand, crouch and stand-up of config/vmc.yaml, the files
    the nodes load; changed copies of the files change it."""
    import yaml

    from scalf_description.config_loader import params_section, read_params_file
    from scalf_estimator import estimator_config
    from scalf_tools.inprocess import InProcessHarness
    from scalf_vmc import vmc_core

    files = {"estimator": estimator_config.default_config_path(),
             "vmc": vmc_core.default_vmc_yaml()}
    in_files = {k: v for f in files.values()
                for k, v in params_section(read_params_file(f, lambda: f)[1]).items()}
    assert _applied(InProcessHarness(), monkeypatch) == {k: in_files[k] for k in OWN}
    changed = {"contact_debounce_ticks": 4, "trust_force_low": 45.0, "trust_force_high": 160.0,
               "prestart_kp": 2800.0, "prestart_kd": 70.0, "fall_kp": 250.0, "fall_kd": 140.0,
               "standup_time": 0.7}
    assert all(changed[k] != in_files[k] for k in OWN)
    for f in files.values():
        doc = yaml.safe_load(f.read_text(encoding="utf-8"))
        section = doc["/**"]["ros__parameters"]
        section.update({k: v for k, v in changed.items() if k in section})
        (tmp_path / f.name).write_text(yaml.safe_dump(doc), encoding="utf-8")
    monkeypatch.setattr(estimator_config, "default_config_path",
                        lambda: tmp_path / files["estimator"].name)
    monkeypatch.setattr(vmc_core, "default_vmc_yaml", lambda: tmp_path / files["vmc"].name)
    assert _applied(InProcessHarness(), monkeypatch) == changed


def _sim_applied(h: Any) -> tuple:
    """The harness's control rate and its SimCore's periods, spawn and IMU noise."""
    s = h.sim
    return h.control_rate, s.control_dt, s.physics_dt, s.spawn, s.spawn_drop, s.imu_noise


def _sim_wanted(v: dict[str, Any]) -> tuple:
    """_sim_applied of the sim.yaml values `v`, as sim_node.py passes them to SimCore."""
    from scalf_sim.readings import ImuNoise

    noise = ImuNoise(gyro_std=v["imu_gyro_noise"], accel_std=v["imu_accel_noise"],
                     quat_std=v["imu_orientation_noise"], gyro_bias=(v["imu_gyro_bias"],) * 3,
                     accel_bias=(v["imu_accel_bias"],) * 3)
    return (v["control_rate"], 1.0 / v["control_rate"], 1.0 / v["physics_rate"], v["spawn"],
            v["spawn_drop"], noise)


def test_the_harness_takes_the_sims_defaults_from_its_file(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The default harness has the rates, spawn and IMU noise of the installed
    config/sim.yaml, the file the sim node loads; a changed copy changes them, and explicit
    arguments still win."""
    import yaml

    from scalf_description.config_loader import params_section, read_params_file
    from scalf_sim import profile
    from scalf_tools.inprocess import InProcessHarness

    f = profile.default_config_path()
    in_file = dict(params_section(read_params_file(f, lambda: f)[1]))
    assert _sim_applied(InProcessHarness()) == _sim_wanted(in_file)
    changed = {"control_rate": 250.0, "physics_rate": 2000.0, "spawn": "crouch",
               "spawn_drop": 0.05, "imu_gyro_noise": 0.01, "imu_accel_noise": 0.02,
               "imu_gyro_bias": 0.001, "imu_accel_bias": -0.003,
               "imu_orientation_noise": 0.002}
    assert all(changed[k] != in_file[k] for k in changed)
    doc = yaml.safe_load(f.read_text(encoding="utf-8"))
    doc["/**"]["ros__parameters"].update(changed)
    (tmp_path / f.name).write_text(yaml.safe_dump(doc), encoding="utf-8")
    monkeypatch.setattr(profile, "default_config_path", lambda: tmp_path / f.name)
    h = InProcessHarness()
    assert _sim_applied(h) == _sim_wanted({**in_file, **changed})
    assert h.period_ns == 4_000_000
    h = InProcessHarness(control_rate=500.0, physics_rate=1000.0, spawn="stand",
                         spawn_drop=0.02, imu_noise={"gyro_std": 0.0, "gyro_bias": 0.0})
    assert _sim_applied(h) == _sim_wanted({**in_file, **changed, "control_rate": 500.0,
                                           "physics_rate": 1000.0, "spawn": "stand",
                                           "spawn_drop": 0.02, "imu_gyro_noise": 0.0,
                                           "imu_gyro_bias": 0.0})


def test_a_scenario_sets_the_nodes_own_parameters_of_the_harness(monkeypatch) -> None:
    """trust_force_low / high and the VMC's crouch and stand-up from a scenario reach the
    harness, neither refused nor ignored."""
    sc = _sc(params={"estimator": {"trust_force_low": 40.0, "trust_force_high": 200.0},
                     "vmc": {"fall_kd": 120.0, "standup_time": 0.5}})
    setup = build_setup(sc)
    assert setup.ignored == {}
    got = _applied(inprocess_run.build_harness(setup), monkeypatch)
    default = _applied(inprocess_run.build_harness(build_setup(_sc())), monkeypatch)
    assert got == {**default, "trust_force_low": 40.0, "trust_force_high": 200.0,
                   "fall_kd": 120.0, "standup_time": 0.5}
    assert default["trust_force_low"] != 40.0 and default["standup_time"] != 0.5


@pytest.mark.parametrize("params,key", [
    ({"sim": {"fault_imu_dropout_prob": 0.1}}, "params.sim.fault_imu_dropout_prob"),
    ({"sim": {"mode": "realtime"}}, "params.sim.mode"),
    ({"vmc": {"lockstep_inputs": False}}, "params.vmc.lockstep_inputs"),
    ({"estimator": {"control_rate": 250.0}}, "params.estimator.control_rate"),
    ({"estimator": {"use_gait_state": True}}, "params.estimator.use_gait_state"),
])
def test_a_parameter_the_harness_cannot_honour_is_refused(params: dict, key: str) -> None:
    with pytest.raises(InProcessUnsupported, match=f"t.yaml: '{key}': not supported"):
        run_scenario_inprocess(_sc(params=params))


def test_a_push_the_sim_would_reject_is_refused() -> None:
    sc = _sc(events=[{"t": 0.5, "push": {"force": [0.0, 30000.0, 0.0]}}])
    with pytest.raises(InProcessUnsupported, match=r"events\[0\].push.force'.*max_force"):
        run_scenario_inprocess(sc)


def test_cli_runs_a_tiny_scenario_end_to_end(tmp_path: Path, capsys) -> None:
    path = tmp_path / "tiny_trot.yaml"
    path.write_text(TINY, encoding="utf-8")
    rc = inprocess_run.main([str(path), "--out", str(tmp_path / "out"), "--progress", "0"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert out.rstrip().splitlines()[-2].endswith("tiny_trot: PASSED (3/3 checks)")
    doc = json.loads((tmp_path / "out" / "inprocess.json").read_text())
    run = doc["runs"][0]
    assert doc["passed"] and run["run"]["ticks"] == 1501
    checks = {c["name"]: c for c in run["checks"]}
    assert checks["no_fall"]["value"] == 0 and checks["gait_sequence"]["value"][-1] == "trot"
    assert checks["min_mean_vx"]["value"] > 0.2         # it walked: the command took effect
    assert "min_mean_vx" in (tmp_path / "out" / "inprocess_checks.csv").read_text()


def test_cli_exit_status(tmp_path: Path, monkeypatch, capsys) -> None:
    short = tmp_path / "short.yaml"
    short.write_text("name: short\nworld: flat\nduration: 0.2\nchecks:\n  min_final_x: 5.0\n")
    assert inprocess_run.main([str(short), "--progress", "0"]) == 1
    assert capsys.readouterr().out.rstrip().endswith("short: FAILED (0/1 checks)")
    bad = tmp_path / "bad.yaml"
    bad.write_text("name: bad\nworld: flat\nduration: 0.2\nparams: {sim: {model_file: x}}\n")
    assert inprocess_run.main([str(bad)]) == 2
    assert "'params.sim.model_file': not supported" in capsys.readouterr().err
    assert inprocess_run.main([str(short), "--set", "gait_fsm.no_such=1"]) == 2
    from scalf_tools.inprocess import InProcessHarness

    real = InProcessHarness.tick

    def tick(self: InProcessHarness) -> Any:
        if self.tick_index == 50:
            raise ValueError("solver blew up")
        return real(self)
    monkeypatch.setattr(InProcessHarness, "tick", tick)
    assert inprocess_run.main([str(short), "--progress", "0"]) == 3
    assert "short: RUN FAILED: the harness failed at t = 0.100 s: ValueError: solver blew up" \
        in capsys.readouterr().out


def test_overrides_are_checked_like_the_file() -> None:
    with pytest.raises(ScenarioError, match="must be a finite number"):
        build_setup(_sc(), overrides={"gait_fsm": {"auto_up_speed": "fast"}})
    with pytest.raises(ScenarioError, match="unknown node"):
        build_setup(_sc(), overrides={"gait": {"auto_up_speed": 1.7}})


def test_flying_trot_turns_do_not_slip_sideways() -> None:
    """scenarios/flying_trot_turn.yaml in the harness (issue 21 item 6): at 2.5 m/s and
    0.3 rad/s the sideslip stays under 0.05 m/s in both turns. Without the planner's turn
    placement (k_centripetal 0) the same run slips outward by over 0.2 m/s, so the check
    can fail; the turns were run (the yaw rate) and the robot was in flying trot."""
    from harness import ROOT
    from scalf_tools.scenario.parse import load_scenario

    sc = load_scenario(ROOT / "scenarios" / "flying_trot_turn.yaml")
    res = run_scenario_inprocess(sc)
    checks = {c.name: c for c in res.checks}
    assert res.passed, {n: (c.value, c.limit) for n, c in checks.items() if not c.passed}
    left, right = checks["max_abs_mean_vy:left"], checks["max_abs_mean_vy:right"]
    assert left.details["mean_yaw_rate_radps"] == pytest.approx(0.3, abs=0.03)
    assert right.details["mean_yaw_rate_radps"] == pytest.approx(-0.3, abs=0.03)
    off = run_scenario_inprocess(sc, overrides={"planner": {"k_centripetal": 0.0}})
    slip = {c.name: c.value for c in off.checks}
    assert slip["max_abs_mean_vy:left"] > 0.15 and slip["max_abs_mean_vy:right"] > 0.15
