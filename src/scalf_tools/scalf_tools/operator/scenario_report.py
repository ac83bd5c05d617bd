"""The scenario runner's report: analyses the bag of a run, evaluates the checks (or, without
checks, the run's health), writes DIR/report.json and prints the tables and the verdict line
(no rclpy)."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import Any

from scalf_tools.evaluation.analyze import json_default
from scalf_tools.evaluation.checks import evaluate_checks, series_from_run
from scalf_tools.evaluation.tables import check_table, segment_table
from scalf_tools.operator.processes import say
from scalf_tools.scenario.model import Scenario


def analyse(sc: Scenario, out: Path, plots: bool) -> tuple[dict[str, Any], list[Any]]:
    """Metrics (DIR/metrics.json, plots) and check results of the bag DIR/bag."""
    from scalf_tools.bag import open_bag
    from scalf_tools.evaluation.metrics import compute_metrics
    from scalf_tools.evaluation.plots import make_plots
    from scalf_tools.evaluation.run_data import load_run

    with open_bag(out / "bag", quiet=True) as bag:
        run = load_run(bag)
        report: dict[str, Any] = {
            "bag": {"path": str(out / "bag"), "salvaged": bag.salvaged,
                    "problems": bag.problems, "start_s": bag.start_time * 1e-9,
                    "end_s": bag.end_time * 1e-9, "topics": run.topics}}
        report.update(compute_metrics(run))
        if plots:
            report["plots"], report["plot_null_reasons"] = make_plots(run, out)
            try:
                from scalf_tools.evaluation.scenario_plot import plot_scenario

                report["plots"]["scenario"] = plot_scenario(run, sc, out)
            except Exception as exc:  # noqa: BLE001 - the checks matter more than a plot
                report["plot_null_reasons"]["scenario"] = f"failed: {exc}"
        series = series_from_run(run)
        report["first_pose_s"] = float(series.t[0])
    (out / "metrics.json").write_text(json.dumps(report, indent=2, default=json_default),
                                      encoding="utf-8")
    return report, evaluate_checks(series, sc)


def scenario_dict(sc: Scenario) -> dict[str, Any]:
    """The scenario as run (for the report)."""
    return {"name": sc.name, "file": sc.source, "description": sc.description,
            "paper": sc.paper, "world": sc.world, "world_params": sc.world_params,
            "profile": sc.profile, "seed": sc.seed,
            "duration_s": sc.duration, "params": sc.params,
            "events": [{"t": e.t, "action": e.action, "what": e.describe(),
                        **({"when": e.when.describe(), "optional": e.optional} if e.when
                           else {})} for e in sc.events]}


def _one_line(text: str) -> str:
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def required_unfired(unfired: list[dict[str, Any]] | None) -> list[dict[str, Any]]:
    """The `when` events that never fired and are not optional: each fails the run."""
    return [u for u in unfired or [] if not u.get("optional")]


def unfired_text(unfired: list[dict[str, Any]] | None) -> str:
    """`events[2] 'circle 2' never fired (x crosses start (+) after 50 s)`; ... ('' if none)."""
    return "; ".join(f"events[{u['index']}] '{u['what']}' never fired ({u['when']})"
                     f"{' (optional)' if u.get('optional') else ''}" for u in unfired or [])


def run_health(sc: Scenario, metrics: dict[str, Any], run_error: str,
               unfired: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """Verdict of a run without checks: the run completed (no node died: `run_error` empty),
    no fall (the falls metric of scalf_tools.evaluation.metrics) unless the scenario allows
    falls, and every `when` event that is not optional fired."""
    falls = ((metrics.get("metrics") or {}).get("falls") or {}).get("count")
    ok = (not run_error and falls is not None and (falls == 0 or sc.allow_fall)
          and not required_unfired(unfired))
    return {"passed": ok, "run_error": run_error, "falls": falls, "allow_fall": sc.allow_fall,
            "unfired_events": list(unfired or [])}


def health_line(h: dict[str, Any]) -> str:
    """The line that stands for the check table of a scenario without checks."""
    run = "the run failed" if h["run_error"] else "no node died"
    falls = "n/a" if h["falls"] is None else h["falls"]
    never = unfired_text(h.get("unfired_events"))
    return (f"no checks: verdict from run health: {run}, falls {falls}"
            f"{' (allowed)' if h['allow_fall'] else ''}{', ' + never if never else ''}  "
            f"{'PASS' if h['passed'] else 'FAIL'}")


def judge(sc: Scenario, metrics: dict[str, Any], checks: list[Any], run_error: str,
          unfired: list[dict[str, Any]] | None = None) -> dict[str, Any]:
    """The report's `checks`, `verdict`, `health` (without checks), `unfired_events` and
    `passed` of a run; `metrics` holds compute_metrics' `metrics` (for the health verdict).
    A `when` event that never fired (not optional) fails the run, with checks or without."""
    out: dict[str, Any] = {"checks": [c.as_dict() for c in checks],
                           "unfired_events": list(unfired or [])}
    if checks:
        out["verdict"] = "checks"
        ok = all(c.passed for c in checks)
    else:
        out["verdict"] = "run health"
        out["health"] = run_health(sc, metrics, run_error, unfired)
        ok = out["health"]["passed"]
    out["passed"] = ok and not run_error and not required_unfired(unfired)
    return out


def summary_tables(metrics: dict[str, Any], checks: list[Any],
                   health: dict[str, Any] | None,
                   unfired: list[dict[str, Any]] | None = None) -> str:
    """The segment table and the check table (without checks: the run-health line), and a
    line per `when` event that never fired (with checks; the health line names them)."""
    lines = [segment_table(metrics),
             check_table(checks) if checks else health_line(health or {})]
    detected = metrics.get("falls_detected")
    if detected is not None:
        lines.append(f"falls detected by the gait FSM: {detected['count']}" + "".join(
            f"; at {e['t']:.2f} s: {e['reason']}" for e in detected["events"]))
    if checks:
        lines += [f"{unfired_text([u])}  {'optional' if u.get('optional') else 'FAIL'}"
                  for u in unfired or []]
    return "\n".join(lines)


def verdict_line(sc: Scenario, checks: list[Any], passed: bool, run_error: str,
                 unfired: list[dict[str, Any]] | None = None) -> tuple[int, str]:
    """Exit status (module docstring) and the verdict line printed last."""
    if run_error:
        return 3, f"{sc.name}: RUN FAILED: {run_error}"
    counts = (f"{sum(c.passed for c in checks)}/{len(checks)} checks" if checks
              else "no checks: verdict from run health")
    never = required_unfired(unfired)
    if never:
        counts += f"; {unfired_text(never)}"
    return (0 if passed else 1), f"{sc.name}: {'PASSED' if passed else 'FAILED'} ({counts})"


def finish(sc: Scenario, out: Path, facts: dict[str, Any], run_error: str = "",
           plots: bool = True, video: bool = False, t0: float | None = None) -> int:
    """Analyse DIR/bag, judge the run, write DIR/report.json and print the tables and, last,
    one verdict line; return the exit status (module docstring)."""
    from scalf_tools.bag import BagError

    t0 = time.monotonic() if t0 is None else t0
    if not run_error and facts.get("died"):
        run_error = f"a node exited on its own before it was stopped: {', '.join(facts['died'])}"
    report: dict[str, Any] = {"scenario": scenario_dict(sc), "run": dict(facts, error=run_error),
                              "passed": False}
    report["run"].setdefault("problems", [])
    # the scenario as run: each `when` event at the /odom stamp it fired at (checks, plots)
    fired = {e["index"]: e["fired_at"] for e in facts.get("events", []) if "fired_at" in e}
    unfired = facts.get("unfired_events", [])
    ran = sc.resolved(fired)

    def failed(reason: str) -> int:
        """No analysis: the report so far and the one line of why."""
        (out / "report.json").write_text(json.dumps(report, indent=2, default=json_default),
                                         encoding="utf-8")
        for p in report["run"]["problems"]:
            say(f"problem: {p}")
        say(f"report {out / 'report.json'}; logs {out / 'logs'}")
        say(f"{sc.name}: RUN FAILED: {reason}")
        return 3

    if not (out / "bag" / "metadata.yaml").exists():
        report["analysis_error"] = "no bag was written"
        return failed(run_error or "no bag was written")
    say("analysing the bag")
    try:
        metrics, checks = analyse(ran, out, plots)
    except (BagError, OSError, ValueError) as exc:
        report["analysis_error"] = _one_line(exc)
        return failed(run_error or f"cannot analyse the bag {out / 'bag'}: {_one_line(exc)}")
    report["metrics"] = metrics.get("metrics")
    if metrics["first_pose_s"] > 0.05:
        report["run"]["problems"].append(
            f"the bag starts at {metrics['first_pose_s']:.3f} s: the recorder missed the start")
    report["plots"] = metrics.get("plots", {})
    report.update(judge(sc, metrics, checks, run_error, unfired))
    if video:
        from scalf_tools.evaluation.scenario_video import render_video

        path, note = render_video(ran, out / "bag", out / "video.mp4")
        report["video"], report["video_note"] = path, note
        say(f"video: {path}" if path else f"no video: {note}")
    report["run"]["analysis_wall_s"] = time.monotonic() - t0 - facts.get("total_wall_s", 0.0)
    (out / "report.json").write_text(json.dumps(report, indent=2, default=json_default),
                                     encoding="utf-8")
    for p in report["run"]["problems"]:
        say(f"problem: {p}")
    print(summary_tables(report.get("metrics") or {}, checks, report.get("health"), unfired),
          flush=True)
    say(f"report {out / 'report.json'}; bag {out / 'bag'}; plots {out}/*.png; logs {out / 'logs'}")
    code, line = verdict_line(sc, checks, report["passed"], run_error, unfired)
    say(line)
    return code
