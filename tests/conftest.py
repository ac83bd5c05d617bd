"""Shared pytest set-up: make the pure-Python cores importable from the source tree.

The colcon overlay (scripts/env.sh) already puts the installed packages on sys.path;
adding the source folders as well lets the unit tests of the cores run before a build.
"""
import sys
from pathlib import Path

_SRC = Path(__file__).resolve().parents[1] / "src"
for _pkg in sorted(_SRC.iterdir()):
    if (_pkg / _pkg.name / "__init__.py").exists() and str(_pkg) not in sys.path:
        sys.path.insert(0, str(_pkg))

import pytest  # noqa: E402

from harness import Graph, Probe, next_domain_id  # noqa: E402


@pytest.fixture
def domain_id() -> int:
    """This test's own ROS_DOMAIN_ID."""
    return next_domain_id()


@pytest.fixture
def graph(domain_id: int, tmp_path: Path, request: pytest.FixtureRequest):
    """Start `ros2 run` children; on teardown stop them and fail if one crashed."""
    g = Graph(domain_id=domain_id, log_dir=tmp_path)
    yield g
    problems = g.stop()
    failed = request.node.stash.get(_FAILED_KEY, False)
    if problems or failed:
        for c in g.children:
            print(f"----- log of {c.name} ({' '.join(c.cmd)}) -----\n{c.log()[-6000:]}")
    if problems:
        pytest.fail("children of the graph misbehaved: " + "; ".join(problems))


@pytest.fixture
def probe(domain_id: int, request: pytest.FixtureRequest):
    """An rclpy probe node in the test process, on the test's domain (spun by the
    SingleThreadedExecutor for tests marked `single_executor_probe`)."""
    p = Probe(domain_id, single_executor=request.node.get_closest_marker(
        "single_executor_probe") is not None)
    yield p
    p.close()


_FAILED_KEY = pytest.StashKey[bool]()


@pytest.hookimpl(wrapper=True, tryfirst=True)
def pytest_runtest_makereport(item: pytest.Item, call: pytest.CallInfo):
    """Remember whether the test body failed, so the graph fixture can print the logs."""
    rep = yield
    if rep.when == "call" and rep.failed:
        item.stash[_FAILED_KEY] = True
    return rep
