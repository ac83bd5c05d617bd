"""Paper scenarios through the runner (issue 9): the full graph with `ros2 run` in lockstep,
`scripts/run_scenario.sh` exit status and report.json checks as the assertions.

The scenario files are the real ones in scenarios/. Over ROS here: the one of
`paper_scenarios.OVER_ROS`, and the pendulum's release over /sim/release_pendulum in a short
run of its own; every one of `paper_scenarios.CHECKS` runs in the in-process harness in
tests/unit/test_paper_scenarios_inprocess.py, and scripts/results.sh runs them all (and the
long ones: the 130 s "8", the slope) over ROS for docs/results.md.
"""

from __future__ import annotations

import json
import os
import subprocess
from pathlib import Path

import pytest

from harness import ROOT, next_domain_id
from paper_scenarios import CHECKS, OVER_ROS
from scalf_description.state_publisher_core import load_state_publisher_config
from scalf_tools.evaluation.tf_check import check_bag

RUNNER = ROOT / "scripts" / "run_scenario.sh"


def _run(scenario: Path, out: Path, timeout: float = 840.0) -> tuple[int, dict, str]:
    env = dict(os.environ, ROS_DOMAIN_ID=str(next_domain_id()))
    p = subprocess.run([str(RUNNER), str(scenario), "--out", str(out), "--no-plots",
                        "--progress", "5"], env=env, capture_output=True, text=True,
                       timeout=timeout, stdin=subprocess.DEVNULL)
    print(p.stdout[-4000:], p.stderr[-2000:])
    report = json.loads((out / "report.json").read_text()) if (out / "report.json").exists() \
        else {}
    return p.returncode, report, p.stdout + p.stderr


def _assert_passed(rc: int, report: dict, names: set[str]) -> dict:
    checks = {c["name"]: c for c in report["checks"]}
    assert names <= set(checks), f"checks missing from the report: {names - set(checks)}"
    failed = {n: (c["value"], c["comparison"], c["limit"]) for n, c in checks.items()
              if not c["passed"]}
    assert not failed, f"failed checks: {failed}"
    assert rc == 0
    assert report["passed"] is True
    assert not report["run"]["error"] and not report["run"]["problems"]
    return checks


@pytest.mark.parametrize("name", OVER_ROS)
def test_paper_scenario(name: str, tmp_path: Path) -> None:
    rc, report, _ = _run(ROOT / "scenarios" / f"{name}.yaml", tmp_path / name)
    got = _assert_passed(rc, report, CHECKS[name])
    assert (tmp_path / name / "bag" / "metadata.yaml").exists()
    assert report["metrics"]["falls"]["count"] == 0
    for c in got.values():
        assert c["value"] is not None and c["limit"] is not None
    # The bag shows the robot: its /tf chain odom -> base_link -> every foot resolves at
    # every tick the state publisher published (publish_frequency of the 500 Hz ticks, with
    # no gap over 0.1 s), equal to /odom and to the leg kinematics (issue 22).
    tf = check_bag(tmp_path / name / "bag")
    print(f"tf_check: {tf.summary()}")
    share = load_state_publisher_config().publish_frequency / 500.0
    assert tf.passed and tf.ticks >= 0.95 * share * tf.estimate_ticks > 300, tf.failures


# pendulum_impact's stimulus over ROS, in 5.5 s of sim time instead of its 11 s: the flying trot
# is entered at about 2.6 s (in the harness), so the bob is released at 3.5 s. Its recovery
# time and tilt are checked on the whole scenario in the harness.
PENDULUM_RELEASE = """\
name: pendulum_release
world: pendulum
world_params: {pendulum_mass: 60.0, pendulum_height: 1.4}
duration: 5.5
events:
  - {t: 0.3, gait: trot}
  - {t: 0.8, gait: flying_trot}
  - {t: 3.5, release_pendulum: {}}
checks:
  gait_at: {limit: flying_trot}
  min_impact_vy: {limit: 0.3, within: 1.5}
  no_fall: true
"""


def test_pendulum_released_over_its_service_strikes_a_flying_trot(tmp_path: Path) -> None:
    """The runner calls /sim/release_pendulum during a flying trot: the bob strikes the torso
    (lateral speed >= 0.3 m/s within 1.5 s: the stimulus) and the robot does not fall."""
    sc = tmp_path / "pendulum_release.yaml"
    sc.write_text(PENDULUM_RELEASE, encoding="utf-8")
    rc, report, _ = _run(sc, tmp_path / "out")
    checks = _assert_passed(rc, report, {"gait_at", "min_impact_vy", "no_fall"})
    assert checks["gait_at"]["value"] == "flying_trot"
    assert report["metrics"]["falls"]["count"] == 0


def test_failing_check_exits_1(tmp_path: Path) -> None:
    """A stand cannot reach 1 m/s: the check fails, the run does not (exit status 1)."""
    sc = tmp_path / "stand.yaml"
    sc.write_text("name: stand_still\nworld: flat\nduration: 1.5\n"
                  "checks:\n  min_mean_vx: {limit: 1.0, from: 0.5}\n  no_fall: true\n",
                  encoding="utf-8")
    rc, report, out = _run(sc, tmp_path / "out")
    assert rc == 1, out
    checks = {c["name"]: c for c in report["checks"]}
    assert not checks["min_mean_vx"]["passed"] and checks["no_fall"]["passed"]
    assert abs(checks["min_mean_vx"]["value"]) < 0.1
    assert report["passed"] is False and not report["run"]["error"]
    assert "FAIL" in out and "PASS" in out


def test_bad_scenario_names_the_key(tmp_path: Path) -> None:
    sc = tmp_path / "bad.yaml"
    sc.write_text("name: bad\nworld: flat\nduration: 5\nevents:\n  - {t: 1, gait: gallop}\n",
                  encoding="utf-8")
    p = subprocess.run([str(RUNNER), str(sc), "--out", str(tmp_path / "o")],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == 2
    assert "'events[0].gait' must be one of" in p.stderr
