"""scalf_tools.evaluation.results: docs/results.md from the reports, with the realistic
profile's in-process seeds beside the ROS run when they are given."""

from __future__ import annotations

import json
from pathlib import Path

from scalf_tools.evaluation.results import build

ROOT = Path(__file__).resolve().parents[2]


def _check(value: float, passed: bool) -> dict:
    return {"name": "min_mean_vx", "description": "mean vx", "value": value,
            "comparison": ">=", "limit": 2.2, "unit": "m/s", "passed": passed}


def _write(path: Path, doc: dict) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(doc), encoding="utf-8")


def test_the_realistic_seeds_stand_beside_the_ros_run(tmp_path: Path) -> None:
    reports, realistic = tmp_path / "reports", tmp_path / "realistic"
    _write(reports / "top_speed_trot" / "report.json", {
        "scenario": {"description": "top speed", "duration_s": 14.0, "paper": {}},
        "passed": True, "checks": [_check(2.5, True)],
        "run": {"run_wall_s": 40.0, "real_time_factor": 0.35}, "plots": {}})
    _write(realistic / "top_speed_trot" / "inprocess.json", {"runs": [
        {"seed": s, "checks": [_check(v, v >= 2.2)], "run": {"error": ""}, "passed": v >= 2.2}
        for s, v in ((0, 2.31), (1, 2.05), (2, 2.40))]})
    text, failed = build(ROOT, reports, tmp_path / "results.md", realistic)
    row = next(line for line in text.splitlines() if line.startswith("| [top_speed_trot]"))
    assert row.endswith(
        "| PASS | 2.310 m/s / 2.050 m/s / 2.400 m/s (2/3 pass; scenario 2/3) |"), row
    assert "| min_mean_vx | >= 2.200 m/s | 2.310 m/s | 2.050 m/s **FAIL** | 2.400 m/s | 2/3 |" \
        in text
    assert "Realistic profile, in-process harness, seeds 0 1 2, 2/3 passed every check" in text
    assert "seeds that passed every check: eight_shape not run, " in text
    assert "top_speed_trot 2/3" in text
    # a scenario with a ROS report but no realistic runs, and one with neither
    assert "| eight_shape | | (not run) | | | | NOT RUN | |" in text
    assert failed == len([n for n in text.splitlines() if "NOT RUN" in n])


def test_without_the_realistic_folder_the_table_is_as_before(tmp_path: Path) -> None:
    reports = tmp_path / "reports"
    _write(reports / "top_speed_trot" / "report.json", {
        "scenario": {"description": "top speed", "duration_s": 14.0, "paper": {}},
        "passed": True, "checks": [_check(2.5, True)], "run": {}, "plots": {}})
    text, _ = build(ROOT, reports, tmp_path / "results.md")
    # (the hand-written notes may speak of the realistic profile; the generated parts not)
    assert "realistic (in-process, per seed)" not in text
    assert "Realistic profile, in-process harness" not in text
    assert "seeds that passed every check" not in text
    row = next(line for line in text.splitlines() if line.startswith("| [top_speed_trot]"))
    assert row.endswith("| 2.500 m/s | PASS |")
