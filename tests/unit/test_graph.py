"""The graph description (scalf_tools.graph): one list of nodes, and what it promises."""

from __future__ import annotations

import re

import pytest

from harness import ROOT
from scalf_tools.graph import CONTROL_GRAPH, TOOL_NODES, control_names, node


def test_every_node_is_an_installed_executable_of_its_package() -> None:
    for n in CONTROL_GRAPH + TOOL_NODES:
        setup = (ROOT / "src" / n.package / "setup.py").read_text(encoding="utf-8")
        assert re.search(rf"['\"]{n.name}\s*=", setup), f"{n.package} has no {n.name} script"


def test_the_node_that_closes_the_loop_starts_last() -> None:
    assert [n.name for n in CONTROL_GRAPH if n.closes_loop] == ["vmc"]
    assert CONTROL_GRAPH[-1].closes_loop and CONTROL_GRAPH[0].name == "sim"
    assert control_names() == tuple(n.name for n in CONTROL_GRAPH)


def test_no_controller_subscribes_to_ground_truth() -> None:
    """Rule 8: a controller node reads only the robot's sensors."""
    controllers = [n for n in CONTROL_GRAPH if n.controller]
    assert {n.name for n in controllers} == {"estimator", "gait_fsm", "planner", "vmc"}
    for n in controllers:
        for path in (ROOT / "src" / n.package / n.package).glob("*.py"):
            code = "\n".join(line.split("#", 1)[0] for line in
                             path.read_text(encoding="utf-8").splitlines())
            assert not re.search(r"create_subscription\([^)]*ground_truth", code, re.S), path


def test_an_unknown_node_is_named_with_the_known_ones() -> None:
    assert node("planner").package == "scalf_planner"
    with pytest.raises(KeyError, match="no node 'planer' in the graph; known: sim, estimator"):
        node("planer")
