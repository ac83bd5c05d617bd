"""docs/results.md from the scenario reports: paper figure vs ours, pass/fail, plots.

`scripts/results.sh [--run] [--reports DIR] [--doc FILE]` =
`python -m scalf_tools.evaluation.results`.
For every paper scenario (PAPER_SCENARIOS, in this order) it reads
`<reports>/<name>/report.json` (written by scripts/run_scenario.sh), copies the scenario's
plots to `docs/results/<name>/` and writes one table row per check: the paper's figure, our
goal (the check's limit), the measured value, pass/fail and the margin. Notes on why a goal
is missed come from `docs/results_notes.yaml` ({scenario: text}), written by hand after
looking at the runs; scenarios without a report are listed as not run. With `--realistic DIR`
it also reads `DIR/<name>/inprocess.json` (`python -m scalf_tools.scenario.inprocess_run
scenarios/<name>.yaml --profile realistic --seed 0 1 2 --out DIR/<name>`) and shows each
check over those seeds beside the ROS run's value.
"""

from __future__ import annotations

import argparse
import json
import shutil
import sys
from pathlib import Path
from typing import Any

from scalf_tools.evaluation.tables import format_value

PAPER_SCENARIOS = ("eight_shape", "pendulum_impact", "transitions", "slope_30deg",
                   "top_speed_trot", "top_speed_flying_trot", "showcase")
PLOTS = {"eight_shape": ("path_xy", "scenario"), "pendulum_impact": ("scenario", "attitude"),
         "transitions": ("foot_forces", "scenario"), "slope_30deg": ("scenario", "attitude"),
         "top_speed_trot": ("scenario",), "top_speed_flying_trot": ("scenario", "foot_forces"),
         "showcase": ("scenario",)}


def _margin(c: dict[str, Any]) -> str:
    v, lim = c.get("value"), c.get("limit")
    if not isinstance(v, (int, float)) or not isinstance(lim, (int, float)) or \
            isinstance(v, bool) or c["comparison"] not in ("<=", ">="):
        return ""
    d = (lim - v) if c["comparison"] == "<=" else (v - lim)
    word = "better than the goal by" if d >= 0 else "short of the goal by"
    return f"{word} {format_value(abs(float(d)), c.get('unit', ''))}"


def _fmt(v: Any, c: dict[str, Any]) -> str:
    return "" if v is None else format_value(v, c.get("unit", ""))


def _goal(c: dict[str, Any]) -> str:
    lim = c["limit"]
    if isinstance(lim, list):
        return " -> ".join(lim)
    return f"{c['comparison']} {format_value(lim, c.get('unit', ''))}"


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _seed_runs(realistic: Path | None, name: str) -> list[dict[str, Any]] | None:
    """The in-process runs of `name` under `realistic` (None: not given or not run)."""
    path = realistic / name / "inprocess.json" if realistic is not None else None
    if path is None or not path.exists():
        return None
    return json.loads(path.read_text(encoding="utf-8")).get("runs", [])


def _seeds_passed(runs: list[dict[str, Any]]) -> str:
    """'k/n': the seeds whose whole run passed (every check, no run error)."""
    return f"{sum(bool(r.get('passed')) for r in runs)}/{len(runs)}"


def _over_seeds(runs: list[dict[str, Any]], check: str) -> str:
    """'v0 / v1 / v2 (k/n pass; scenario j/n)' of one check over the seeds' runs."""
    vals, ok = [], 0
    for r in runs:
        c = next((c for c in r.get("checks", []) if c["name"] == check), None)
        if c is None:
            vals.append("-")
            continue
        vals.append(format_value(c["value"], c.get("unit", "")) if c["value"] is not None
                    else "n/a")
        ok += bool(c["passed"])
    return f"{' / '.join(vals)} ({ok}/{len(runs)} pass; scenario {_seeds_passed(runs)})"


def _seed_table(runs: list[dict[str, Any]], checks: list[dict[str, Any]]) -> list[str]:
    """The section's table of the realistic profile: one row per check, one column per
    seed, and how many seeds passed."""
    seeds = [r.get("seed") for r in runs]
    out = ["", f"Realistic profile, in-process harness, seeds {' '.join(map(str, seeds))}, "
           f"{_seeds_passed(runs)} passed every check "
           "(sensor noise and delay, actuator lag, payload, CoM offset and ground friction "
           "drawn per seed; docs/sim_profiles.md):", "",
           "| check | goal | " + " | ".join(f"seed {s}" for s in seeds) + " | passed |",
           "|---|---|" + "---|" * len(seeds) + "---|"]
    for c in checks:
        cells, ok = [], 0
        for r in runs:
            rc = next((x for x in r.get("checks", []) if x["name"] == c["name"]), None)
            cells.append("-" if rc is None else
                         format_value(rc["value"], rc.get("unit", "")) + (
                             "" if rc["passed"] else " **FAIL**"))
            ok += bool(rc and rc["passed"])
        out.append(f"| {_cell(c['name'])} | {_cell(_goal(c))} | "
                   + " | ".join(_cell(x) for x in cells) + f" | {ok}/{len(runs)} |")
    errors = [f"seed {r.get('seed')}: {r['run']['error']}" for r in runs
              if r.get("run", {}).get("error")]
    if errors:
        out += ["", "Run errors: " + "; ".join(errors)]
    return out


def build(root: Path, reports: Path, doc: Path,
          realistic: Path | None = None) -> tuple[str, int]:
    """Write the results document; return (text, number of failed scenarios). `realistic`:
    the folder of the in-process runs with the realistic profile (a column and a table per
    scenario), if given."""
    import yaml

    notes_file = root / "docs" / "results_notes.yaml"
    notes = yaml.safe_load(notes_file.read_text(encoding="utf-8")) if notes_file.exists() \
        else {}
    notes = notes or {}
    img_root = doc.parent / "results"
    lines = ["# Results: the paper's experiments re-run (issue 9)", "",
             "Generated by `scripts/results.sh` from the scenario reports "
             f"(`{_rel(reports, root)}/<scenario>/report.json`); do not edit by hand (notes: "
             "`docs/results_notes.yaml`). Every scenario is a file in `scenarios/`, run with "
             "`scripts/run_scenario.sh scenarios/<name>.yaml --out DIR` on the full ROS graph "
             "in lockstep (docs/scenarios.md defines every check). \"Paper\" is Chen et al. "
             "2019's figure, \"goal\" our limit (to beat the paper), \"measured\" this run "
             "(the scenario's own profile, `ideal` unless it names one)"
             + (", \"realistic\" the same check in the in-process harness with the "
                "`realistic` sensor and actuator profile, one value per seed "
                f"(`{_rel(realistic, root)}/<scenario>/inprocess.json`)."
                if realistic is not None else "."),
             "", "| scenario | paper | check | paper's figure | goal | measured | result |"
             + (" realistic (in-process, per seed) |" if realistic is not None else ""),
             "|---|---|---|---|---|---|---|" + ("---|" if realistic is not None else "")]
    sections = []
    failed = 0
    summary = []
    real_summary = []
    for name in PAPER_SCENARIOS:
        rep_path = reports / name / "report.json"
        seed_runs = _seed_runs(realistic, name)
        if realistic is not None:
            real_summary.append((name, _seeds_passed(seed_runs) if seed_runs else "not run"))
        if not rep_path.exists():
            lines.append(f"| {name} | | (not run) | | | | NOT RUN |"
                         + (" |" if realistic is not None else ""))
            summary.append((name, "not run"))
            failed += 1
            continue
        rep = json.loads(rep_path.read_text(encoding="utf-8"))
        sc = rep["scenario"]
        ok = bool(rep.get("passed"))
        failed += 0 if ok else 1
        summary.append((name, "PASS" if ok else "FAIL"))
        sec = sc.get("paper", {}).get("section", "")
        checks = rep.get("checks", [])
        try:   # the paper's figures as the scenario file states them now
            from scalf_tools.scenario.parse import load_scenario

            papers = {c.name: c.paper for c in load_scenario(
                root / "scenarios" / f"{name}.yaml").checks}
            for c in checks:
                if c.get("paper") is None:
                    c["paper"] = papers.get(c["name"])
        except (OSError, ValueError):
            pass
        head = [c for c in checks if c.get("paper") is not None] or checks[:1]
        for c in head:
            lines.append(f"| [{name}](#{name}) | {sec} | {_cell(c['name'])} "
                         f"| {_cell(_fmt(c.get('paper'), c))} | {_cell(_goal(c))} | "
                         f"{_cell(format_value(c['value'], c.get('unit', '')))} | "
                         f"{'PASS' if c['passed'] else '**FAIL**'} |"
                         + ("" if realistic is None else
                            f" {_cell(_over_seeds(seed_runs, c['name']))} |" if seed_runs
                            else " not run |"))
        run = rep.get("run", {})
        sec_lines = [f"## {name}", "", f"**{'PASS' if ok else 'FAIL'}**. "
                     f"{sc.get('description', '')}", "",
                     f"Paper ({sec}, {sc.get('paper', {}).get('figure', '')}): "
                     f"{sc.get('paper', {}).get('claim', '')}.", "",
                     f"Run: {sc['duration_s']:g} s of sim time in "
                     f"{run.get('run_wall_s', 0):.0f} s wall "
                     f"(x{run.get('real_time_factor', 0):.2f} real time on the shared "
                     f"machine): `scripts/run_scenario.sh scenarios/{name}.yaml --out DIR`.",
                     "", "| check | what | goal | measured | result | margin |",
                     "|---|---|---|---|---|---|"]
        for c in checks:
            sec_lines.append(f"| {_cell(c['name'])} | {_cell(c['description'])}"
                             + (f" ({_cell(c['note'])})" if c.get("note") else "")
                             + f" | {_cell(_goal(c))} | "
                             f"{_cell(format_value(c['value'], c.get('unit', '')))} | "
                             f"{'PASS' if c['passed'] else '**FAIL**'} | {_margin(c)} |")
        det = []
        for c in checks:
            extra = {k: v for k, v in c.get("details", {}).items()
                     if k != "params" and not isinstance(v, (list, dict))}
            if extra:
                det.append(f"- `{c['name']}`: " + ", ".join(f"{k} {_short(v)}"
                                                          for k, v in extra.items()))
            for k in ("crossings", "changes"):
                if isinstance(c.get("details", {}).get(k), list):
                    det.append(f"- `{c['name']}` {k}: " + "; ".join(
                        ", ".join(f"{a} {_short(b)}" for a, b in row.items())
                        for row in c["details"][k][:12]))
        if seed_runs:
            sec_lines += _seed_table(seed_runs, checks)
        if det:
            sec_lines += ["", "Details:", ""] + det
        if run.get("error"):
            sec_lines += ["", f"Run error: {run['error']}"]
        for p in run.get("problems", []):
            sec_lines.append(f"- run problem: {p}")
        if name in notes:
            sec_lines += ["", f"Note: {' '.join(str(notes[name]).split())}"]
        plots = rep.get("plots") or {}
        dest = img_root / name
        for key in PLOTS.get(name, ("scenario",)):
            src = plots.get(key)
            if src and Path(src).exists():
                dest.mkdir(parents=True, exist_ok=True)
                shutil.copy2(src, dest / Path(src).name)
                sec_lines += ["", f"![{name} {key}](results/{name}/{Path(src).name})"]
        sections.append("\n".join(sec_lines))
    lines += ["", "Summary: " + ", ".join(f"{n} {s}" for n, s in summary), ""]
    if realistic is not None:
        lines += ["Realistic profile, in-process, seeds that passed every check: "
                  + ", ".join(f"{n} {s}" for n, s in real_summary), ""]
    text = "\n".join(lines) + "\n" + "\n\n".join(sections) + "\n"
    doc.write_text(text, encoding="utf-8")
    return text, failed


def _short(v: Any) -> str:
    return f"{v:.3f}" if isinstance(v, float) else str(v)


def _rel(p: Path, root: Path) -> str:
    try:
        return str(p.resolve().relative_to(root.resolve()))
    except ValueError:
        return str(p)


def main(argv: list[str] | None = None) -> None:
    """CLI: `python -m scalf_tools.evaluation.results [--reports DIR] [--doc FILE]
    [--root DIR]`."""
    ap = argparse.ArgumentParser(prog="results.sh", description=__doc__.split("\n")[0])
    ap.add_argument("--root", default=".", help="repository root (default .)")
    ap.add_argument("--reports", default="out/scenarios",
                    help="folder with <scenario>/report.json (default out/scenarios)")
    ap.add_argument("--doc", default="docs/results.md", help="document to write")
    ap.add_argument("--realistic", default=None,
                    help="folder with <scenario>/inprocess.json of the realistic profile's "
                         "in-process runs (a column per check, a table per scenario)")
    args = ap.parse_args(argv)
    root = Path(args.root)
    doc = Path(args.doc)
    _, failed = build(root, Path(args.reports), doc,
                      Path(args.realistic) if args.realistic else None)
    print(f"results: wrote {doc} ({failed} scenario(s) failed or not run)")
    sys.exit(0)


if __name__ == "__main__":
    main()
