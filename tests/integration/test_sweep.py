"""Sweeps through the engine's local mode (issue 23): `scripts/sweep.sh sweeps/ci_small.yaml`
on a local Dask cluster of 2 workers, its rows, maps and summary, a re-run that skips the
finished points, a bad sweep file, and a point whose worker dies."""

from __future__ import annotations

import csv
import os
import subprocess
import sys
from pathlib import Path

import pytest

from harness import ROOT

SWEEP = ROOT / "scripts" / "sweep.sh"


def _sweep(*args: str, timeout: float = 900.0) -> subprocess.CompletedProcess:
    p = subprocess.run([str(SWEEP), *args], capture_output=True, text=True, timeout=timeout,
                       stdin=subprocess.DEVNULL)
    print(p.stdout[-3000:], p.stderr[-3000:])
    return p


def _rows(out: Path) -> list[dict[str, str]]:
    with (out / "rows.csv").open(newline="") as fh:
        return list(csv.DictReader(fh))


@pytest.fixture(scope="module")
def small(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, subprocess.CompletedProcess]:
    """The CI sweep, run once for this module (also installs dask on first use)."""
    out = tmp_path_factory.mktemp("sweep") / "ci_small"
    return out, _sweep(str(ROOT / "sweeps" / "ci_small.yaml"), "--out", str(out),
                       "--workers", "2")


def test_the_small_sweep_runs_every_point_and_checks_the_rows(small) -> None:
    out, p = small
    assert p.returncode == 0, p.stderr[-2000:]
    rows = _rows(out)
    assert len(rows) == 4
    assert {(int(r["force"]), int(r["direction_deg"])) for r in rows} == \
        {(500, 90), (500, 270), (3000, 90), (3000, 270)}
    for r in rows:
        assert r["status"] == "ok", r["error"]
        # the stimulus: the push of the point's force acted at its time and moved the robot
        assert float(r["push_force_N"]) == pytest.approx(float(r["force"]))
        assert float(r["push_at_s"]) == pytest.approx(3.0)
        assert float(r["check.min_impact_dv.value"]) > 0.1, r
        assert r["survived"] == r["check.no_fall"], "survival is the no_fall check"
    weak = [r for r in rows if r["force"] == "500"]
    assert all(r["survived"] == "true" for r in weak), "a 500 N push felled the trotting robot"
    strong = {r["direction_deg"]: float(r["check.min_impact_dv.value"]) for r in rows
              if r["force"] == "3000"}
    assert min(strong.values()) > max(float(r["check.min_impact_dv.value"]) for r in weak), \
        "a 3000 N push moved the robot less than a 500 N one"
    assert len({r["worker"] for r in rows}) == 2, "the points did not run on both workers"
    png = out / "map_direction_deg_force.png"
    assert png.read_bytes()[:4] == b"\x89PNG"
    summary = (out / "summary.md").read_text()
    assert "points: 4 of 4; ok 4, error 0" in summary
    assert "dask.distributed, 2 workers" in summary
    assert "ETA" in p.stdout


def test_a_rerun_skips_the_finished_points(small) -> None:
    out, _ = small
    before = (out / "rows.csv").read_text()
    p = _sweep(str(ROOT / "sweeps" / "ci_small.yaml"), "--out", str(out), "--workers", "2",
               timeout=300.0)
    assert p.returncode == 0, p.stderr[-2000:]
    assert "4 already in" in p.stdout and "0 to run" in p.stdout
    assert (out / "rows.csv").read_text() == before


def test_a_bad_sweep_file_exits_2_in_one_line(small, tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"name: bad\nscenario: {ROOT / 'scenarios' / 'push_trot.yaml'}\naxes:\n"
                   "  - {name: force, set: events.push.speed, values: [1]}\n")
    p = _sweep(str(bad), "--out", str(tmp_path / "o"), timeout=300.0)
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert err and err[-1].startswith("sweep: ") and "axes[0].set" in err[-1], p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "o" / "rows.csv").exists(), "a bad file must not start the sweep"


def _dies_on_first_attempt(task: dict) -> dict:
    """A point that dies with its worker (os._exit) on its first attempt, or on every
    attempt when `always`; each attempt appends a line to its marker file."""
    marker = Path(task["marker"])
    first = not marker.exists()
    with marker.open("a") as fh:
        fh.write(f"{os.getpid()}\n")
    if task["always"] or (first and task["dies"]):
        os._exit(1)
    return {"id": task["id"], "index": task["index"], "status": "ok", "pid": os.getpid()}


@pytest.mark.parametrize("workers", [1, 2])
def test_a_point_whose_worker_dies_is_retried_once_then_an_error_row(small, tmp_path: Path,
                                                                     workers: int) -> None:
    """A point dying once is retried and passes; one dying every time is an error row after
    two attempts; a point that never dies is an ok row, also when it waited on the worker
    that died or its result was lost with it (Dask charges a death to every task assigned
    to that worker: with one worker, all three share it)."""
    import cloudpickle

    from scalf_tools.sweep.engine import run_tasks

    cloudpickle.register_pickle_by_value(sys.modules[__name__])
    spec = [("palways", True, True), ("ponce", False, True), ("pgood", False, False)]
    tasks = [{"id": name, "index": i, "values": {"a": i}, "always": always, "dies": dies,
              "marker": str(tmp_path / name)} for i, (name, always, dies) in enumerate(spec)]
    rows: list[dict] = []
    info = run_tasks(tasks, rows.append, _dies_on_first_attempt, workers=workers)
    assert info["local"] and info["workers"] == workers
    by_id = {r["id"]: r for r in rows}
    assert len(rows) == 3 and set(by_id) == {"palways", "ponce", "pgood"}, rows
    attempts = {name: len((tmp_path / name).read_text().split()) for name, _, _ in spec}
    # A finished point whose result was still on a worker that died later runs once more.
    assert attempts["palways"] == 2 and attempts["ponce"] >= 2 and attempts["pgood"] >= 1, \
        attempts
    assert by_id["ponce"]["status"] == "ok", by_id["ponce"]
    assert by_id["pgood"]["status"] == "ok", by_id["pgood"]
    assert by_id["palways"]["status"] == "error"
    assert "worker died 2 times" in by_id["palways"]["error"]
    assert by_id["palways"]["attempts"] == 2
