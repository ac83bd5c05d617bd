"""A scenario file in the in-process harness, judged by its own checks (no rclpy, no DDS).

    python -m scalf_tools.scenario.inprocess_run SCENARIO.yaml [--seed N [N ...]]
        [--set NODE.NAME=VALUE ...] [--out DIR] [--progress S]

`run_scenario_inprocess` builds `scalf_tools.inprocess.InProcessHarness` from the scenario's
world and node parameters (`inprocess_setup`), applies its events at the first tick with
t_k >= t (pushes as the sim applies a /disturbance stamped t), turns the TickLogs into the
`RunData` a bag would give (`inprocess_series`) and judges it with the ROS runner's own code:
`compute_metrics`, `series_from_run`, `evaluate_checks` and `scenario_report`'s verdict and
tables. Exit status as docs/scenarios.md: 0 passed, 1 a check failed, 2 bad file or options
(also: a parameter or event the harness cannot run), 3 the run failed.
"""

from __future__ import annotations

import argparse
import dataclasses
import csv
import json
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from scalf_tools.evaluation.checks import CheckResult, evaluate_checks, series_from_run
from scalf_tools.scenario.inprocess_setup import InProcessSetup, InProcessUnsupported, build_setup
from scalf_tools.scenario.model import ACTIONS, Event, Scenario
from scalf_tools.scenario.triggers import PoseTriggers, yaw_of_quat
from scalf_tools.scenario.validate import ScenarioError, where

TAG = "[inprocess]"


@dataclass
class InProcessResult:
    """One in-process run of a scenario and its verdict."""

    scenario: Scenario
    seed: int
    checks: list[CheckResult]
    metrics: dict[str, Any]             # compute_metrics(): {"metrics", "null_reasons"}
    judged: dict[str, Any]              # scenario_report.judge(): verdict, health, passed
    run: dict[str, Any]                 # events, ticks, wall, real-time factor, ignored, error
    logs: list[Any] = field(default_factory=list)   # the TickLogs (keep_logs=True)

    @property
    def passed(self) -> bool:
        """Every check passed (without checks: healthy) and the run completed."""
        return bool(self.judged["passed"])

    def rows(self) -> list[dict[str, Any]]:
        """One row per check: name, value, comparison, limit, unit, passed."""
        return [{"name": c.name, "value": c.value, "comparison": c.comparison,
                 "limit": c.limit, "unit": c.unit, "passed": c.passed} for c in self.checks]

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (report.json's keys where they mean the same)."""
        from scalf_tools.operator.scenario_report import scenario_dict

        return {"scenario": scenario_dict(self.scenario), "runner": "inprocess",
                "seed": self.seed, "run": self.run, "metrics": self.metrics.get("metrics"),
                **self.judged}


class EventPlayer:
    """Applies a scenario's events to a harness: pushes scheduled up front (the harness
    applies each from the first tick at or after its t, for the sim's
    disturbance_duration), the other timed ones at the first tick with t_k >= t, and a
    `when` event (scenario.triggers) after the tick whose estimate met its condition, so it
    acts from the next tick (over ROS: the runner publishes on that tick's /odom)."""

    def __init__(self, sc: Scenario, harness: Any, setup: InProcessSetup) -> None:
        self.h = harness
        self.sc = sc
        self.applied: list[dict[str, Any]] = []
        max_force, max_torque, max_pending = setup.push_limits
        pushes = [(i, e) for i, e in enumerate(sc.events) if e.action == "push"]
        if len(pushes) > max_pending:
            raise InProcessUnsupported(f"{where(sc.source, 'events')}: {len(pushes)} pushes, "
                                       f"more than the sim's disturbance_max_pending "
                                       f"{max_pending}: the sim node would reject the rest")
        for i, e in enumerate(sc.events):
            if e.action not in ACTIONS:
                raise InProcessUnsupported(f"{where(sc.source, f'events[{i}]')}: action "
                                           f"{e.action!r} is not supported in-process")
        for i, e in pushes:
            for what, vec, lim in (("force", e.value.force, max_force),
                                   ("torque", e.value.torque, max_torque)):
                if np.linalg.norm(vec) > lim:
                    raise InProcessUnsupported(
                        f"{where(sc.source, f'events[{i}].push.{what}')}: "
                        f"{np.linalg.norm(vec):.0f} exceeds the sim's disturbance_max_{what} "
                        f"{lim:.0f}: the sim node would reject this push")
            harness.push(e.t, np.array(e.value.force), setup.push_duration,
                         np.array(e.value.torque))
            self.applied.append({"t": e.t, "what": e.describe(), "applied_at": e.t})
        self.timed = [(int(round(e.t * 1e9)), e) for e in sc.events
                      if e.action != "push" and e.t is not None]
        self.done = 0
        self.triggers = PoseTriggers(sc.conditions())

    @property
    def next_event(self) -> str:
        """Description of the next timed event ('-' when none is left)."""
        return self.timed[self.done][1].describe() if self.done < len(self.timed) else "-"

    def _act(self, e: Event) -> None:
        if e.action == "gait":
            self.h.request = e.value
        elif e.action == "cmd_vel":
            self.h.cmd_vel = tuple(float(v) for v in e.value)
        else:
            self.h.sim.release_pendulum()

    def before_tick(self, t_ns: int) -> None:
        """Apply every timed event with t <= t_k (call before the harness's tick k)."""
        while self.done < len(self.timed) and self.timed[self.done][0] <= t_ns:
            e = self.timed[self.done][1]
            self._act(e)
            self.applied.append({"t": e.t, "what": e.describe(), "applied_at": t_ns * 1e-9,
                                 "action": e.action, "value": e.value})
            self.done += 1

    def after_tick(self, log: Any) -> None:
        """Feed tick k's estimate (as /odom: only once the estimator is ready) to the
        conditions and apply the events it fired; they act from tick k+1."""
        if not log.est_ready or not self.triggers.watch:
            return
        w, x, y, z = (float(v) for v in log.est_quat)
        for i in self.triggers.update(log.t, float(log.est_position[0]),
                                      float(log.est_position[1]), yaw_of_quat(w, x, y, z)):
            e = self.sc.events[i]
            self._act(e)
            self.applied.append({"index": i, "t": None, "what": e.describe(),
                                 "when": e.when.describe(),   # type: ignore[union-attr]
                                 "fired_at": log.t, "applied_at": log.t + self.h.dt,
                                 "action": e.action, "value": e.value})

    def unfired(self) -> list[dict[str, Any]]:
        """The `when` events that never fired (the run's report)."""
        return self.sc.unfired(self.triggers.pending())


def build_harness(setup: InProcessSetup) -> Any:
    """The harness with the scenario's core configs and the estimator's and VMC's own
    parameters (the nodes' values, not the defaults)."""
    from scalf_estimator.estimator_core import EstimatorCore
    from scalf_gait_fsm.gait_core import GaitFsm
    from scalf_planner.planner_core import PlannerCore
    from scalf_tools.inprocess import InProcessHarness
    from scalf_vmc.vmc_core import VmcCore

    h = InProcessHarness(**setup.harness_kwargs)
    h.est = EstimatorCore(h.robot, setup.estimator_config)
    h.vmc = VmcCore(h.robot, setup.vmc_gains)
    h.fsm = GaitFsm(setup.fsm_config)
    h.planner = PlannerCore(h.robot, setup.planner_config)
    # The FSM node steps from the first ready estimate with its initial request (none
    # received yet): the FSM and the planner are in the loop from the start.
    h.request = setup.fsm_config.initial_request
    return h


def run_scenario_inprocess(sc: Scenario, seed: int | None = None,
                           overrides: dict[str, dict[str, Any]] | None = None,
                           progress: Callable[[float, float, str], None] | None = None,
                           progress_period: float = 1.0, keep_logs: bool = False
                           ) -> InProcessResult:
    """Run a scenario in the harness and judge it with its checks.

    seed: the sim's `seed` (IMU noise; None: the scenario's, default 0); overrides: extra
    node parameters {node: {name: value}} on top of the scenario's `params` (checked like
    them); progress(sim_s, wall_s, next_event) is called every `progress_period` sim s.
    Raises ScenarioError (InProcessUnsupported) for what the harness cannot run; a run that
    fails midway returns a result with run['error'] (checks on the ticks so far)."""
    from scalf_tools.evaluation.metrics import compute_metrics
    from scalf_tools.operator.scenario_report import judge
    from scalf_tools.scenario.inprocess_series import run_data_from_logs

    setup = build_setup(sc, seed, overrides)
    h = build_harness(setup)
    player = EventPlayer(sc, h, setup)
    n_ticks = -(-int(round(sc.duration * 1e9)) // h.period_ns)   # the sim's stop_after
    logs: list[Any] = []
    error = ""
    wall0 = time.perf_counter()
    next_print = 0.0
    try:
        for k in range(n_ticks + 1):       # ticks 0 .. N: t = 0 .. duration, as the bag
            player.before_tick(k * h.period_ns)
            logs.append(h.tick())
            player.after_tick(logs[-1])
            if progress is not None and logs[-1].t >= next_print:
                progress(logs[-1].t, time.perf_counter() - wall0, player.next_event)
                next_print += progress_period
    except (ValueError, RuntimeError, ArithmeticError) as exc:   # a core or MuJoCo gave up
        error = f"the harness failed at t = {len(logs) * h.dt:.3f} s: {type(exc).__name__}: " \
                f"{exc}"
    wall = time.perf_counter() - wall0
    sim_s = logs[-1].t if logs else 0.0   # the last tick's time, as /clock
    run: dict[str, Any] = {
        "seed": setup.harness_kwargs["seed"], "ticks": len(logs), "sim_s": sim_s,
        "run_wall_s": wall, "real_time_factor": sim_s / max(wall, 1e-9),
        "events": [{k: v for k, v in e.items() if k not in ("action", "value")}
                   for e in player.applied],
        "harness": {k: (dataclasses.asdict(v) if dataclasses.is_dataclass(v) else v)
                    for k, v in setup.harness_kwargs.items()},
        "model_mismatch": h.sim.model_mismatch(),
        "ignored_params": setup.ignored, "error": error, "unfired_events": player.unfired()}
    checks: list[CheckResult] = []
    metrics: dict[str, Any] = {"metrics": {}, "null_reasons": {}}
    if len(logs) > 1:
        data = run_data_from_logs(logs, player.applied)
        metrics = compute_metrics(data)
        checks = evaluate_checks(series_from_run(data), sc.resolved(player.triggers.fired))
    elif not error:
        error = "no tick was run"
    return InProcessResult(scenario=sc, seed=run["seed"], checks=checks, metrics=metrics,
                           judged=judge(sc, metrics, checks, error, run["unfired_events"]),
                           run=run, logs=logs if keep_logs else [])


# ---------------------------------------------------------------------------- CLI
def say(text: str) -> None:
    """A log line of the in-process runner."""
    print(f"{TAG} {text}", flush=True)


def parse_set(items: list[str]) -> dict[str, dict[str, Any]]:
    """`NODE.NAME=VALUE` options -> {node: {name: value}} (VALUE read as YAML)."""
    import yaml

    out: dict[str, dict[str, Any]] = {}
    for item in items:
        key, eq, raw = item.partition("=")
        node, dot, name = key.partition(".")
        if not (eq and dot and name):
            raise ScenarioError(f"--set {item!r}: expected NODE.NAME=VALUE "
                                "(e.g. gait_fsm.auto_up_speed=1.7, vmc.vmc.torso.k_x=1200)")
        try:
            out.setdefault(node, {})[name] = yaml.safe_load(raw)
        except yaml.YAMLError:
            raise ScenarioError(f"--set {item!r}: VALUE is not a YAML scalar") from None
    return out


def write_summary(out: Path, results: list[InProcessResult]) -> Path:
    """DIR/inprocess.json (every run) and DIR/inprocess_checks.csv (one row per check)."""
    from scalf_tools.evaluation.analyze import json_default

    out.mkdir(parents=True, exist_ok=True)
    path = out / "inprocess.json"
    doc = {"runs": [r.as_dict() for r in results], "passed": all(r.passed for r in results)}
    path.write_text(json.dumps(doc, indent=2, default=json_default), encoding="utf-8")
    with (out / "inprocess_checks.csv").open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(("scenario", "seed", "check", "value", "comparison", "limit", "unit",
                    "passed"))
        for r in results:
            for row in r.rows():
                w.writerow((r.scenario.name, r.seed, *(json.dumps(row[k], default=json_default)
                                                       if isinstance(row[k], list) else row[k]
                                                       for k in ("name", "value", "comparison",
                                                                 "limit", "unit", "passed"))))
    return path


def main(argv: list[str] | None = None) -> int:
    """CLI entry point; returns the exit status."""
    from scalf_tools.operator.scenario_report import summary_tables, verdict_line
    from scalf_tools.scenario.parse import add_profile_argument, load_scenario

    ap = argparse.ArgumentParser(prog="python -m scalf_tools.scenario.inprocess_run",
                                 description=__doc__.split("\n")[0])
    ap.add_argument("scenario", help="scenario YAML file (docs/scenarios.md)")
    ap.add_argument("--seed", type=int, nargs="+", default=[None], metavar="N",
                    help="the sim's seed (sensor noise, drawn payload and friction), one run "
                    "per seed (default: the scenario's, else 0)")
    add_profile_argument(ap)
    ap.add_argument("--set", action="append", default=[], metavar="NODE.NAME=VALUE",
                    help="an extra node parameter, as in the file's params (repeatable)")
    ap.add_argument("--out", help="write DIR/inprocess.json and DIR/inprocess_checks.csv")
    ap.add_argument("--progress", type=float, default=1.0,
                    help="progress line period [s sim], 0 = none (default 1)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, profile=args.profile)
        overrides = parse_set(args.set)
        build_setup(sc, None, overrides)          # a bad parameter fails before any run
    except ScenarioError as exc:
        print(f"inprocess_run: {exc}", file=sys.stderr)
        return 2

    def show(t: float, wall: float, nxt: str) -> None:
        say(f"sim {t:6.1f} / {sc.duration:.1f} s  wall {wall:5.1f} s  "
            f"x{t / wall if wall > 0.5 else 0.0:.2f} real time  next event: {nxt}")

    results, codes = [], []
    for seed in args.seed:
        say(f"{sc.name}: world {sc.world} {sc.world_params or ''}, {sc.duration:g} s, "
            f"{len(sc.events)} events, {len(sc.checks)} checks, profile {sc.profile}, seed "
            f"{'(scenario)' if seed is None else seed}; in-process harness, no DDS")
        try:
            r = run_scenario_inprocess(sc, seed, overrides, show if args.progress > 0 else None,
                                       args.progress or 1.0)
        except ScenarioError as exc:
            print(f"inprocess_run: {exc}", file=sys.stderr)
            return 2
        results.append(r)
        say(f"ran {r.run['sim_s']:.2f} s of sim time in {r.run['run_wall_s']:.1f} s wall "
            f"(x{r.run['real_time_factor']:.2f} real time)")
        for name, why in r.run["ignored_params"].items():
            say(f"ignored parameter {name}: {why}")
        print(summary_tables(r.metrics.get("metrics") or {}, r.checks, r.judged.get("health"),
                             r.run["unfired_events"]), flush=True)
        code, line = verdict_line(sc, r.checks, r.passed, r.run["error"],
                                  r.run["unfired_events"])
        codes.append(code)
        say(line)
    if args.out:
        say(f"summary {write_summary(Path(args.out), results)}")
    if len(results) > 1:
        ok = sum(r.passed for r in results)
        say(f"{sc.name}: {'PASSED' if ok == len(results) else 'FAILED'} "
            f"({ok}/{len(results)} seeds)")
    return 3 if 3 in codes else max(codes)


if __name__ == "__main__":
    sys.exit(main())
