"""The scenario runner's verdict (`scalf_tools.operator.scenario_run.main`) without a ROS graph.

`run_graph` (which starts the nodes) is replaced by a stand-in that writes a synthetic bag
and returns the facts of a run, or raises the RunError of a failed one; everything after it
(bag analysis, checks, report, exit status, printed lines) is the real code.
"""

from __future__ import annotations

import json
import signal
from pathlib import Path
from typing import Any, Callable

import numpy as np
import pytest

from harness import ROOT
from scalf_tools.operator import scenario_run
from scalf_tools.bag import BagWriter, make_qos
from scalf_tools.operator.processes import RunError, ros_cmd
from scalf_tools.bag.typesupport import TypeRegistry, share_dirs

ODOM = "nav_msgs/msg/Odometry"


@pytest.fixture(autouse=True)
def _keep_sigterm() -> Any:
    """main() installs its own SIGTERM handler: give the test process its own back."""
    old = signal.getsignal(signal.SIGTERM)
    yield
    signal.signal(signal.SIGTERM, old)


def _truth_bag(path: Path, z: np.ndarray, dt: float = 0.01) -> None:
    """A bag with /ground_truth/odom only: the torso at rest at heights z (one per tick)."""
    reg = TypeRegistry(dirs=[ROOT / "src", *share_dirs()])
    reg.ensure(ODOM)
    T = reg.store.types
    w = BagWriter(path)
    w.add_topic("/ground_truth/odom", ODOM, *reg.definition(ODOM), [make_qos()])
    for k, zk in enumerate(z):
        ns = int(round(k * dt * 1e9))
        vec = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
        msg = T[ODOM](
            header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](
                sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000), frame_id="odom"),
            child_frame_id="base_link",
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](
                position=T["geometry_msgs/msg/Point"](x=0.0, y=0.0, z=float(zk)),
                orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0)),
                covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](
                twist=T["geometry_msgs/msg/Twist"](linear=vec, angular=vec),
                covariance=np.zeros(36)))
        w.write("/ground_truth/odom", ns, bytes(reg.store.serialize_cdr(msg, ODOM)))
    w.close()


def _scenario(tmp_path: Path, extra: str = "") -> Path:
    f = tmp_path / "s.yaml"
    f.write_text(f"name: s\nworld: flat\nduration: 2.0\n{extra}", encoding="utf-8")
    return f


def _main(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture,
          fake_run: Callable[[Path], dict[str, Any]], extra: str = ""
          ) -> tuple[int, list[str], str, dict[str, Any]]:
    """main() with `fake_run(out)` as the run; (exit status, stdout lines, stderr, report)."""
    def run_graph(sc: Any, out: Path, domain_id: int, timeout: float,
                  progress_period: float) -> dict[str, Any]:
        (out / "logs").mkdir(parents=True, exist_ok=True)
        return fake_run(out)

    monkeypatch.setattr(scenario_run, "run_graph", run_graph)
    out = tmp_path / "out"
    with pytest.raises(SystemExit) as exc:
        scenario_run.main([str(_scenario(tmp_path, extra)), "--out", str(out), "--no-plots",
                           "--domain", "3"])
    cap = capsys.readouterr()
    report = json.loads((out / "report.json").read_text(encoding="utf-8"))
    return exc.value.code, cap.out.strip().splitlines(), cap.err, report


def _clean(z: np.ndarray) -> Callable[[Path], dict[str, Any]]:
    def run(out: Path) -> dict[str, Any]:
        _truth_bag(out / "bag", z)
        return {"domain_id": 3, "events": [], "problems": [], "total_wall_s": 1.0}
    return run


def test_failed_run_with_an_empty_bag_exits_3_in_one_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """The sim died at start-up: the recorder closed an empty bag. Exit 3, the last line says
    why, and the analysis of the empty bag is no traceback."""
    def run(out: Path) -> dict[str, Any]:
        BagWriter(out / "bag").close()
        raise RunError("sim exited while waiting for the recorder to receive the sim's topics")

    code, lines, err, report = _main(tmp_path, monkeypatch, capsys, run)
    assert code == 3
    assert "Traceback" not in "\n".join(lines) + err
    assert "RUN FAILED: sim exited while waiting for the recorder" in lines[-1]
    assert report["passed"] is False and report["run"]["error"].startswith("sim exited")


def test_empty_bag_after_a_clean_run_exits_3_in_one_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """A bag without poses: exit 3 and one line, no traceback."""
    def empty(out: Path) -> dict[str, Any]:
        BagWriter(out / "bag").close()
        return {"domain_id": 3, "events": [], "problems": [], "total_wall_s": 1.0}

    code, lines, err, report = _main(tmp_path, monkeypatch, capsys, empty)
    assert code == 3 and "Traceback" not in "\n".join(lines) + err
    assert "RUN FAILED: cannot analyse the bag" in lines[-1]
    assert "no /ground_truth/odom and no /odom" in lines[-1]
    assert report["passed"] is False


def test_unreadable_bag_exits_3_in_one_line(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """A bag that cannot be read (bad metadata.yaml, no .mcap): exit 3 and one line."""
    def garbage(out: Path) -> dict[str, Any]:
        (out / "bag").mkdir()
        (out / "bag" / "metadata.yaml").write_text("rosbag2: [\n", encoding="utf-8")
        return {"domain_id": 3, "events": [], "problems": [], "total_wall_s": 1.0}

    code, lines, err, _ = _main(tmp_path, monkeypatch, capsys, garbage)
    assert code == 3 and "Traceback" not in "\n".join(lines) + err
    assert "RUN FAILED: cannot analyse the bag" in lines[-1]


def test_no_checks_verdict_from_run_health(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """No checks: a clean run without a fall passes (exit 0) and the table says so."""
    code, lines, _, report = _main(tmp_path, monkeypatch, capsys, _clean(np.full(201, 0.8)))
    assert code == 0, lines
    assert any("no checks: verdict from run health" in ln and "PASS" in ln for ln in lines)
    assert "PASSED (no checks: verdict from run health)" in lines[-1]
    assert "0/0" not in "\n".join(lines)
    assert report["passed"] is True and report["verdict"] == "run health"


def test_no_checks_a_fall_fails_unless_the_scenario_allows_it(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """No checks: a fall (scalf_tools.evaluation.criteria) fails the run; allow_fall: true
    lets it pass."""
    z = np.where(np.arange(201) > 150, 0.3, 0.8)
    code, lines, _, report = _main(tmp_path, monkeypatch, capsys, _clean(z))
    assert code == 1
    assert any("no checks: verdict from run health" in ln and "FAIL" in ln for ln in lines)
    assert report["passed"] is False and report["health"]["falls"] == 1
    code, lines, _, report = _main(tmp_path, monkeypatch, capsys, _clean(z),
                                   extra="allow_fall: true\n")
    assert code == 0, lines
    assert report["passed"] is True and report["health"]["falls"] == 1


WHEN_EVENTS = """events:
  - {t: 0.5, cmd_vel: {vx: 0.5}}
  - {when: {after: 1.0, crosses: {axis: x, value: start}}, cmd_vel: {vx: 0.0}, label: stop}
  - {when: {after: 1.0, crosses: {axis: yaw_turned, value: 6.283}}, gait: stand,
     label: turned, optional: OPT}
checks:
  no_fall: true
"""


@pytest.mark.parametrize("optional", [False, True])
def test_a_when_event_that_never_fired_fails_the_run_unless_optional(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture,
        optional: bool) -> None:
    """The run facts of the ROS runner (operator.ros_operator.PoseWatch): events[1] fired at
    the /odom stamp 1.5 s, events[2] never. Its checks pass; the unfired event fails the run
    (exit 1, named in the last line and in report.json) unless it is optional."""
    def run(out: Path) -> dict[str, Any]:
        facts = _clean(np.full(201, 0.8))(out)
        facts["events"] = [{"t": 0.5, "what": "cmd_vel", "published_at": 0.502},
                           {"index": 1, "t": None, "what": "stop", "when": "...",
                            "fired_at": 1.5, "published_at": 1.504}]
        facts["unfired_events"] = [{"index": 2, "what": "turned", "optional": optional,
                                    "when": "yaw_turned crosses 6.283 (+) after 1 s"}]
        return facts

    extra = WHEN_EVENTS.replace("OPT", str(optional).lower())
    code, lines, _, report = _main(tmp_path, monkeypatch, capsys, run, extra=extra)
    assert report["checks"][0]["passed"] is True                 # no_fall
    assert report["unfired_events"][0]["index"] == 2
    assert report["scenario"]["events"][1]["when"] == "x crosses start (+) after 1 s, ref t 0.5 s"
    never = "events[2] 'turned' never fired (yaw_turned crosses 6.283 (+) after 1 s)"
    assert any(never in ln for ln in lines[:-1])                 # a line under the check table
    if optional:
        assert code == 0 and report["passed"] is True, lines
        assert lines[-1].endswith("s: PASSED (1/1 checks)")
    else:
        assert code == 1 and report["passed"] is False
        assert lines[-1].endswith(f"s: FAILED (1/1 checks; {never})")


def test_sim_command_passes_an_integer_parameter_as_an_integer(tmp_path: Path) -> None:
    """world_params: {rough_seed: 7} reaches the sim as rough_seed:=7 (an INTEGER)."""
    from scalf_tools.scenario.parse import load_scenario

    f = tmp_path / "r.yaml"
    f.write_text("name: r\nworld: rough\nduration: 2.0\n"
                 "world_params: {rough_seed: 7, friction: 1}\n", encoding="utf-8")
    cmd = ros_cmd("scalf_sim", "sim", load_scenario(f).sim_params())
    assert "rough_seed:=7" in cmd and "friction:=1.0" in cmd


def test_the_vmc_of_the_realistic_robot_gets_its_second_params_file() -> None:
    """ros_cmd(..., profile) adds config/<exe>.<profile>.yaml after the node's own file, so
    it wins over it and the -p values win over both; no file for the ideal robot."""
    cmd = ros_cmd("scalf_vmc", "vmc", {"vmc.torque_loop_gain_swing": 0.25}, "realistic")
    files = [cmd[i + 1] for i, a in enumerate(cmd) if a == "--params-file"]
    assert [Path(f).name for f in files] == ["vmc.yaml", "vmc.realistic.yaml"]
    assert cmd.index("-p") > cmd.index(files[1])
    ideal = ros_cmd("scalf_vmc", "vmc", {}, "ideal")
    assert [Path(ideal[i + 1]).name for i, a in enumerate(ideal) if a == "--params-file"] \
        == ["vmc.yaml"]


def test_no_checks_a_node_that_died_fails_the_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture) -> None:
    """A node found dead when the runner stopped the graph: the run failed (exit 3), and the
    run-health line of a scenario without checks says FAIL."""
    def run(out: Path) -> dict[str, Any]:
        facts = _clean(np.full(201, 0.8))(out)
        facts["problems"] = ["estimator exited on its own with status 1"]
        facts["died"] = ["estimator (status 1)"]
        return facts

    code, lines, _, report = _main(tmp_path, monkeypatch, capsys, run)
    assert code == 3
    assert any("no checks: verdict from run health: the run failed" in ln and "FAIL" in ln
               for ln in lines)
    assert "RUN FAILED" in lines[-1] and "estimator (status 1)" in lines[-1]
    assert report["passed"] is False


def test_help_prints_every_option(capsys: pytest.CaptureFixture[str]) -> None:
    """`run_scenario.sh --help` exits 0 with the usage (a stray '%' in a help text made
    argparse raise ValueError)."""
    with pytest.raises(SystemExit) as exc:
        scenario_run.main(["--help"])
    assert exc.value.code == 0
    out = " ".join(capsys.readouterr().out.split())
    assert "--domain" in out and "pid % 50" in out
