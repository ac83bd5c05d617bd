"""`scripts/sweep.sh SWEEP.yaml --out DIR [--address ADDR] [--workers N]`: run a sweep's
points in the in-process harness on Dask, write DIR/rows.csv as they finish, then the maps
(DIR/map_*.png) and DIR/summary.md.

Exit status: 0 every point ran (whatever it survived), 1 some points are error rows, 2 a bad
sweep file or option (one line naming the key), 3 the engine failed."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from typing import Any

from scalf_tools.sweep.spec import Sweep, SweepError, apply_point, load_sweep

TAG = "[sweep]"


def say(text: str) -> None:
    """A log line of the sweep runner."""
    print(f"{TAG} {text}", flush=True)


def _clock(s: float) -> str:
    s = max(0, int(round(s)))
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


class Progress:
    """A progress line with counts and an ETA from the finished points' pace."""

    def __init__(self, total: int, done_before: int, tty: bool) -> None:
        self.total, self.done, self.before = total, done_before, done_before
        self.ok = self.failed = self.errors = 0
        self.t0 = time.monotonic()
        self.tty = tty

    def update(self, row: dict[str, Any]) -> None:
        """Count one finished row and print the line."""
        self.done += 1
        if row.get("status") != "ok":
            self.errors += 1
        elif row.get("survived"):
            self.ok += 1
        else:
            self.failed += 1
        elapsed = time.monotonic() - self.t0
        ran = self.done - self.before
        eta = elapsed / ran * (self.total - self.done) if ran else 0.0
        width = 30
        fill = int(width * self.done / max(self.total, 1))
        line = (f"{TAG} [{'#' * fill}{'.' * (width - fill)}] {self.done}/{self.total} "
                f"survived {self.ok}, not {self.failed}, errors {self.errors}; elapsed "
                f"{_clock(elapsed)}, ETA {_clock(eta)}")
        print(("\r" + line) if self.tty else line, end="" if self.tty else "\n", flush=True)

    def close(self) -> None:
        """End the progress line."""
        if self.tty:
            print(flush=True)


def tasks_of(sweep: Sweep, skip: set[str]) -> tuple[list[dict[str, Any]], int]:
    """The tasks of the points without a row yet, and the number of points in all."""
    points = sweep.points()
    checks = list(sweep.scenario_doc.get("checks") or {})
    out = []
    for p in points:
        if p.id in skip:
            continue
        doc, seed = apply_point(sweep, p)
        out.append({"id": p.id, "index": p.index, "values": p.values, "doc": doc,
                    "src": str(sweep.scenario_path), "seed": seed, "profile": sweep.profile,
                    "survival": sweep.survival, "preconditions": sweep.preconditions,
                    "checks": checks})
    return out, len(points)


def columns_of(sweep: Sweep) -> list[str]:
    """rows.csv's header."""
    from scalf_tools.sweep.point import FIXED_COLUMNS, check_columns

    return ([a.name for a in sweep.axes] + list(FIXED_COLUMNS)
            + check_columns(list(sweep.scenario_doc.get("checks") or {})))


def write_results(sweep: Sweep, rows: list[dict[str, Any]], out: Path,
                  info: dict[str, Any]) -> list[Path]:
    """The maps and summary.md (and summary.json) from every row in DIR."""
    from scalf_tools.sweep.maps import engine_overhead, plot_map, summary_markdown

    runs = []
    old = out / "summary.json"
    if old.exists():
        try:
            prev = json.loads(old.read_text(encoding="utf-8"))
            runs = list(prev.get("runs") or ([prev] if prev.get("ran") else []))
        except (ValueError, AttributeError):
            runs = []
    if info.get("ran"):
        runs.append({k: info.get(k) for k in ("engine", "address", "workers", "ran", "wall_s",
                                              "task_s")})
    info = dict(info, overhead_s=engine_overhead(rows), scenario=str(sweep.scenario_path.name),
                survival=sweep.survival, preconditions=sweep.preconditions, runs=runs)
    paths = []
    for x, y in sweep.maps:
        name = f"map_{x}" + (f"_{y}" if y else "") + ".png"
        title = (f"{sweep.name}: survived ({sweep.survival or 'every check'}) over {x}"
                 + (f" x {y}" if y else ""))
        paths.append(plot_map(rows, x, y, title, out / name,
                              {a.name: a.unit for a in sweep.axes}))
    md = summary_markdown(sweep.name, rows, [a.name for a in sweep.axes], sweep.maps, info)
    (out / "summary.md").write_text(md + "\n", encoding="utf-8")
    (out / "summary.json").write_text(json.dumps(info, indent=2, default=str) + "\n",
                                      encoding="utf-8")
    return paths + [out / "summary.md"]


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    from scalf_tools.sweep.engine import EngineError, engine_available, run_tasks
    from scalf_tools.sweep.point import run_point
    from scalf_tools.sweep.store import RowStore

    ap = argparse.ArgumentParser(prog="scripts/sweep.sh", description=__doc__.split("\n")[0])
    ap.add_argument("sweep", help="sweep YAML file (docs/robustness_maps.md)")
    ap.add_argument("--out", required=True, help="results directory (a re-run skips the "
                    "points it already holds)")
    ap.add_argument("--address", help="an existing Dask scheduler, e.g. tcp://host:8786 "
                    "(default: a local cluster)")
    ap.add_argument("--workers", type=int, help="local worker processes (default: all cores)")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print("sweep: --workers must be >= 1", file=sys.stderr)
        return 2
    try:
        sweep = load_sweep(args.sweep)
    except SweepError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out)
    try:
        store = RowStore(out, columns_of(sweep))
    except ValueError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return 2
    tasks, total = tasks_of(sweep, store.finished_ids())
    say(f"{sweep.name}: {total} points ({sweep.mode}) of {sweep.scenario_path.name}, "
        f"{total - len(tasks)} already in {store.path}, {len(tasks)} to run")
    if not engine_available():
        print("sweep: dask.distributed is not installed: run the sweep with scripts/sweep.sh "
              "(it installs it on first use)", file=sys.stderr)
        return 3
    progress = Progress(total, total - len(tasks), sys.stdout.isatty())

    def on_row(row: dict[str, Any]) -> None:
        store.append(row)
        progress.update(row)

    t0 = time.monotonic()
    info: dict[str, Any] = {"points": total, "ran": len(tasks)}
    try:
        if tasks:
            info.update(run_tasks(tasks, on_row, run_point, args.address, args.workers))
    except EngineError as exc:
        progress.close()
        print(f"sweep: {exc}", file=sys.stderr)
        return 3
    progress.close()
    rows = store.rows()
    ran_ids = {t["id"] for t in tasks}
    info.update(wall_s=time.monotonic() - t0,
                task_s=sum(float(r.get("task_wall_s") or 0.0) for r in rows
                           if r["id"] in ran_ids))
    info["engine"] = info.get("kind", "none (nothing to run)")
    for p in write_results(sweep, rows, out, info):
        say(f"wrote {p}")
    errors = [r for r in rows if r.get("status") != "ok"]
    for r in errors[:5]:
        say(f"error at point {r['index']}: {r.get('error')}")
    say(f"{sweep.name}: {len(rows)}/{total} points, "
        f"{sum(bool(r.get('survived')) for r in rows)} survived, {len(errors)} errors; "
        f"{_clock(info['wall_s'])} wall")
    return 1 if errors else 0


if __name__ == "__main__":
    sys.exit(main())
