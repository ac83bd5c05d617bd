"""Sweep files, points, rows and maps (scalf_tools.sweep; the engine runs in
tests/integration/test_sweep.py)."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from scalf_tools.sweep.maps import engine_overhead, plot_map, summary_markdown, survival_grid
from scalf_tools.sweep.spec import SweepError, apply_point, load_sweep
from scalf_tools.sweep.store import RowStore

ROOT = Path(__file__).resolve().parents[2]


def _sweep(tmp_path: Path, body: str, scenario: str = "push_trot.yaml") -> Path:
    p = tmp_path / "s.yaml"
    p.write_text(f"name: t\nscenario: {ROOT / 'scenarios' / scenario}\n"
                 + textwrap.dedent(body), encoding="utf-8")
    return p


def test_shipped_sweeps_load_and_span_their_grids() -> None:
    sizes = {"ci_small": 4, "push_trot": 96, "push_flying_trot": 96, "pendulum_mass": 9,
             "friction_slope": 20, "push_trot_realistic": 96}
    for name, n in sizes.items():
        s = load_sweep(ROOT / "sweeps" / f"{name}.yaml")
        pts = s.points()
        assert len(pts) == n, name
        assert len({p.id for p in pts}) == n, f"{name}: point ids are not unique"


def test_row_columns_are_unique_for_every_shipped_sweep() -> None:
    """A check may be named like a metric (pendulum_impact's max_abs_roll_deg): its columns
    must not overwrite the metric's."""
    from scalf_tools.sweep.cli import columns_of

    for path in sorted((ROOT / "sweeps").glob("*.yaml")):
        cols = columns_of(load_sweep(path))
        assert len(cols) == len(set(cols)), f"{path.name}: a column twice"


def test_a_push_point_sets_magnitude_direction_and_stride_phase(tmp_path: Path) -> None:
    s = load_sweep(_sweep(tmp_path, """
        axes:
          - {name: f, set: events.push.force, values: [3000]}
          - {name: d, set: events.push.direction_deg, values: [90, 225]}
          - {name: ph, set: events.push.phase, values: [0.5]}
    """))
    doc, seed = apply_point(s, s.points()[1])
    push = next(e for e in doc["events"] if "push" in e)
    fx, fy, fz = push["push"]["force"]
    assert math.hypot(fx, fy) == pytest.approx(3000.0)
    assert math.degrees(math.atan2(fy, fx)) % 360 == pytest.approx(225.0)
    # trot_step_frequency 1.5 Hz: half a stride is 1/3 s after the base t = 3 s
    assert push["t"] == pytest.approx(3.0 + 0.5 / 1.5)
    assert seed is None
    base = next(e for e in s.scenario_doc["events"] if "push" in e)
    assert base["t"] == 3.0 and base["push"]["force"] == [0.0, 2000.0, 0.0], "base changed"


def test_world_param_node_param_and_seed_axes(tmp_path: Path) -> None:
    s = load_sweep(_sweep(tmp_path, """
        axes:
          - {name: mu, set: world_params.friction, values: [0.5]}
          - {name: kx, set: params.vmc.vmc.torso.k_x, values: [900.0]}
          - {name: seed, set: seed, values: [4]}
    """, "slope_30deg.yaml"))
    doc, seed = apply_point(s, s.points()[0])
    assert doc["world_params"]["friction"] == 0.5
    assert doc["params"]["vmc"]["vmc.torso.k_x"] == 900.0
    assert seed == 4


def test_random_points_are_seeded(tmp_path: Path) -> None:
    body = """
        points: {random: 5, seed: 3}
        axes:
          - {name: f, set: events.push.force, range: {from: 0, to: 3000}}
          - {name: d, set: events.push.direction_deg, values: [0, 90]}
    """
    a = load_sweep(_sweep(tmp_path, body)).points()
    b = load_sweep(_sweep(tmp_path, body)).points()
    assert [p.values for p in a] == [p.values for p in b]
    assert all(0 <= p.values["f"] <= 3000 and p.values["d"] in (0, 90) for p in a)
    assert len({p.values["f"] for p in a}) == 5


@pytest.mark.parametrize("body, key", [
    ("axes: []\n", "axes"),
    ("axes:\n  - {name: f, set: events.nosuch.force, values: [1]}\n", "axes[0].set"),
    ("axes:\n  - {name: f, set: events.push.speed, values: [1]}\n", "axes[0].set"),
    ("axes:\n  - {name: f, set: world_params.friction, values: [0.5]}\n", "axes"),
    ("axes:\n  - {name: f, set: events.push.force, range: {from: 0, to: 1}}\n",
     "axes[0].range.num"),
    ("axes:\n  - {name: f, set: events.push.force, values: [1], range: {from: 0, to: 1}}\n",
     "axes[0]"),
    ("axes:\n  - {name: f, set: events.push.force, values: [1]}\nsurvival: nope\n",
     "survival"),
    ("axes:\n  - {name: f, set: events.push.force, values: [1]}\nmaps: [{x: g}]\n",
     "maps[0].x"),
    ("axes:\n  - {name: f, set: events.push.force, values: [99999]}\n", "axes"),
    ("axez: []\n", "axez"),
    ("axes:\n  - {name: f, set: events.push.force, values: [1]}\npreconditions: [nope]\n",
     "preconditions[0]"),
])
def test_a_bad_sweep_file_names_the_key(tmp_path: Path, body: str, key: str) -> None:
    with pytest.raises(SweepError) as err:
        load_sweep(_sweep(tmp_path, body))
    text = str(err.value)
    assert f": {key}:" in text or f": {key} " in text, text
    assert "\n" not in text


def test_rows_round_trip_and_resume(tmp_path: Path) -> None:
    cols = ["f", "id", "status", "survived", "max_abs_roll_deg", "error"]
    st = RowStore(tmp_path, cols)
    st.append({"f": 1000, "id": "p0123", "status": "ok", "survived": True,
               "max_abs_roll_deg": 3.25, "error": ""})
    st.append({"f": 2000, "id": "p9999", "status": "error", "survived": False,
               "error": "boom, with a comma"})
    again = RowStore(tmp_path, cols)
    assert again.finished_ids() == {"p0123"}, "an error row is run again on a re-run"
    rows = again.rows()
    assert rows[0]["survived"] is True and rows[0]["max_abs_roll_deg"] == 3.25
    assert rows[1]["error"] == "boom, with a comma"
    again.append({"f": 2000, "id": "p9999", "status": "ok", "survived": True})
    assert again.finished_ids() == {"p0123", "p9999"}
    assert [r["status"] for r in again.rows()] == ["ok", "ok"], "the newest row counts"
    with pytest.raises(ValueError):
        RowStore(tmp_path, cols + ["other"])


def test_maps_and_summary(tmp_path: Path) -> None:
    rows = [{"f": f, "d": d, "status": "ok", "survived": f < 3000, "passed": f < 3000,
             "worker": "w1", "started_at": 10.0 * i, "finished_at": 10.0 * i + 9.5}
            for i, (f, d) in enumerate((f, d) for f in (1000, 3000) for d in (90, 270))]
    rows.append({"f": 1000, "d": 90, "status": "error", "survived": False})
    xs, ys, cells = survival_grid(rows, "d", "f")
    assert xs == [90, 270] and ys == [1000, 3000]
    assert cells[(90, 1000)] == (1, 2) and cells[(270, 3000)] == (0, 1)
    assert engine_overhead(rows) == pytest.approx(0.5)
    png = plot_map(rows, "d", "f", "t", tmp_path / "m.png")
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    md = summary_markdown("t", rows, ["f", "d"], [("d", "f")], {"points": 5})
    assert "| 1000 | 1/2 | 1/1 |" in md


def test_invalid_points_are_left_out_of_the_maps() -> None:
    rows = [{"f": 1, "status": "ok", "valid": True, "survived": True},
            {"f": 1, "status": "ok", "valid": False, "survived": False},
            {"f": 1, "status": "error", "survived": False}]
    _, _, cells = survival_grid(rows, "f", None)
    assert cells[(1, None)] == (1, 2)
    md = summary_markdown("t", rows, ["f"], [], {"preconditions": ["gait_at"]})
    assert "preconditions: gait_at; invalid points (a precondition failed, left out of the " \
        "maps): 1" in md
