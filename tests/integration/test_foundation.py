"""Foundation: the fallback `ros2 run`, and every scalf_msgs type across two processes."""

from __future__ import annotations

import json
import shutil

import pytest

from harness import wait_for
from scalf_tools.msg_utils import SCALF_MSG_TYPES, fill_sample, msg_class, to_dict


def test_every_scalf_msgs_type_crosses_processes(graph) -> None:
    """A `ros2 run` publisher and a `ros2 run` echo exchange one sample of every type."""
    graph.start("scalf_tools", "msg_selftest", name="pub", params={"mode": "pub"})
    echo = graph.start("scalf_tools", "msg_selftest", name="echo", params={"mode": "echo"})
    wait_for(lambda: echo.proc.poll() is not None, 30.0, "the echo to receive every type")
    assert echo.proc.returncode == 0, echo.log()
    received = {}
    for line in echo.log().splitlines():
        if line.startswith("{"):
            item = json.loads(line)
            received[item["type"]] = item["data"]
    assert sorted(received) == sorted(SCALF_MSG_TYPES)
    for i, type_name in enumerate(SCALF_MSG_TYPES):
        expected = to_dict(fill_sample(msg_class(type_name)(), seed=i + 1))
        assert received[type_name] == expected, type_name


def test_every_message_has_header_and_units() -> None:
    """Each definition has a std_msgs/Header and a unit comment on every field."""
    from ament_index_python.packages import get_package_share_directory
    from pathlib import Path

    share = Path(get_package_share_directory("scalf_msgs")) / "msg"
    for type_name in SCALF_MSG_TYPES:
        text = (share / (type_name.split("/")[-1] + ".msg")).read_text()
        fields = [ln for ln in text.splitlines()
                  if ln.strip() and not ln.startswith("#") and "=" not in ln.split("#")[0]]
        assert fields[0].split()[0] == "std_msgs/Header", type_name
        for ln in fields[1:]:
            assert "[" in ln.split("#", 1)[1], f"{type_name}: no unit on '{ln}'"
        for ln in text.splitlines():
            if "=" in ln.split("#")[0]:
                name = ln.split("=")[0].split()[-1]
                assert name == name.upper(), f"{type_name}: constant {name} not UPPER_CASE"


@pytest.mark.skipif(shutil.which("ros2") is None, reason="no ros2 on PATH: source env.sh")
def test_ros2_run_resolves_and_fails_clearly(graph) -> None:
    """`ros2 run` starts a console script; unknown package/executable exit non-zero clearly."""
    ok = graph.run(["ros2", "pkg", "executables", "scalf_tools"])
    assert ok.returncode == 0 and "scalf_tools msg_selftest" in ok.stdout
    bad_pkg = graph.run(["ros2", "run", "no_such_package_xyz", "foo"])
    assert bad_pkg.returncode != 0
    assert "no_such_package_xyz" in bad_pkg.stderr and "not found" in bad_pkg.stderr
    bad_exe = graph.run(["ros2", "run", "scalf_tools", "no_such_exe"])
    assert bad_exe.returncode != 0
    assert "no_such_exe" in bad_exe.stderr or "No executable found" in bad_exe.stderr
    # --ros-args are passed through: an invalid mode makes the node itself exit with 2.
    bad_arg = graph.run(["ros2", "run", "scalf_tools", "msg_selftest",
                         "--ros-args", "-p", "mode:=bogus"], timeout=30)
    assert bad_arg.returncode == 2, bad_arg.stderr
    assert "bogus" in bad_arg.stderr


def test_fallback_rejects_unimplemented_verbs(graph) -> None:
    """The fallback names the verbs it implements (skipped with a real ros2cli)."""
    res = graph.run(["ros2", "bag", "info", "x"])
    if "SCalf fallback" not in res.stderr:
        pytest.skip("a real ros2cli is installed")
    assert res.returncode == 2 and "implemented verbs" in res.stderr
