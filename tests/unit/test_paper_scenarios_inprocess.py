"""Every paper scenario of the suite in the in-process harness (the cores the nodes run,
composed without DDS): the scenario file's own checks as the assertions, as over ROS in
tests/integration/test_scenarios.py (which runs `paper_scenarios.OVER_ROS` of them); 11-23 s
of sim time each, at several times real time."""

from __future__ import annotations

import pytest

from harness import ROOT
from paper_scenarios import CHECKS
from scalf_tools.scenario.inprocess_run import run_scenario_inprocess
from scalf_tools.scenario.parse import load_scenario


@pytest.mark.parametrize("name", sorted(CHECKS))
def test_paper_scenario_in_process(name: str) -> None:
    res = run_scenario_inprocess(load_scenario(ROOT / "scenarios" / f"{name}.yaml"))
    checks = {c.name: c for c in res.checks}
    print(f"{name}: " + ", ".join(f"{c.name} {c.value} {c.comparison} {c.limit}"
                                  for c in res.checks))
    assert CHECKS[name] <= set(checks), f"checks missing: {CHECKS[name] - set(checks)}"
    failed = {n: (c.value, c.comparison, c.limit) for n, c in checks.items() if not c.passed}
    assert not failed, f"failed checks: {failed}"
    assert not res.run["error"] and not res.run["unfired_events"]
    assert res.passed
    assert res.metrics["metrics"]["falls"]["count"] == 0
    for c in checks.values():
        assert c.value is not None and c.limit is not None
    assert res.run["sim_s"] >= res.scenario.duration - 0.01, "the run reached its end"
