"""One sweep point in the in-process harness, as a flat result row (runs in a worker)."""

from __future__ import annotations

import os
import socket
import time
import traceback
from typing import Any

# The row's fixed columns after the axes; then per check `check.<name>` (pass) and
# `check.<name>.value` (a prefix no fixed column has: a check may be named like a metric).
FIXED_COLUMNS = ("id", "index", "status", "valid", "passed", "survived", "checks_failed",
                 "fell", "max_abs_roll_deg", "max_abs_pitch_deg", "vx_error_mean", "push_force_N",
                 "push_at_s", "sim_s", "task_wall_s", "started_at", "finished_at", "worker",
                 "attempts", "error")  # attempts: on an error row of a worker that died


def check_columns(check_names: list[str]) -> list[str]:
    """The two columns of each check of the base scenario."""
    return [c for name in check_names for c in (f"check.{name}", f"check.{name}.value")]


def _metric(m: dict[str, Any], *path: str) -> Any:
    for p in path:
        if not isinstance(m, dict):
            return None
        m = m.get(p)   # type: ignore[assignment]
    return m


def run_point(task: dict[str, Any]) -> dict[str, Any]:
    """Run one point: `task` holds id, index, values, doc (the scenario), src, seed, profile
    survival (a check name or None) and preconditions (check names: the point is valid when
    they passed). Never raises: a failure is a row with status error."""
    started = time.time()
    row: dict[str, Any] = {"id": task["id"], "index": task["index"], **task["values"],
                           "started_at": round(started, 3),
                           "worker": f"{socket.gethostname()}:{os.getpid()}"}
    try:
        from scalf_tools.scenario.inprocess_run import run_scenario_inprocess
        from scalf_tools.scenario.parse import parse_scenario

        sc = parse_scenario(task["doc"], task["src"])
        if task.get("profile"):
            sc.profile = task["profile"]
        r = run_scenario_inprocess(sc, task.get("seed"))
        m = r.metrics.get("metrics") or {}
        by_name = {c.name: c for c in r.checks}
        for name in task["checks"]:
            c = by_name.get(name)
            row[f"check.{name}"] = None if c is None else bool(c.passed)
            row[f"check.{name}.value"] = None if c is None else c.value
        failed = [c.name for c in r.checks if not c.passed]
        surv = task.get("survival")
        survived = r.passed if surv is None else bool(row.get(f"check.{surv}")) \
            and not r.run["error"]
        push = next((e for e in r.run["events"] if str(e.get("what", "")).startswith("push")
                     or e.get("label") == "push"), None)
        push_ev = sc.first_event("push")
        row.update({
            "status": "error" if r.run["error"] else "ok", "passed": bool(r.passed),
            "valid": all(bool(row.get(f"check.{c}")) for c in task.get("preconditions", [])),
            "survived": bool(survived), "checks_failed": ";".join(failed),
            "fell": _metric(m, "falls", "fell"),
            "max_abs_roll_deg": _abs_max(_metric(m, "attitude", "roll_deg")),
            "max_abs_pitch_deg": _abs_max(_metric(m, "attitude", "pitch_deg")),
            "vx_error_mean": _metric(m, "velocity_tracking", "/gait_state.cmd_vel", "vx",
                                     "mean"),   # actual - command [m/s]
            "push_force_N": (None if push_ev is None else
                             round(float(sum(f * f for f in push_ev.value.force) ** 0.5), 3)),
            "push_at_s": None if push is None else push.get("applied_at"),
            "sim_s": r.run["sim_s"], "error": r.run["error"]})
    except Exception as exc:  # noqa: BLE001 - one bad point must not end the sweep
        row.update({"status": "error", "passed": False, "survived": False,
                    "error": f"{type(exc).__name__}: {exc}",
                    "traceback": traceback.format_exc(limit=6)})
    row["finished_at"] = round(time.time(), 3)
    row["task_wall_s"] = round(row["finished_at"] - started, 3)
    return row


def _abs_max(stats: Any) -> float | None:
    if not isinstance(stats, dict) or stats.get("min") is None:
        return None
    return round(max(abs(float(stats["min"])), abs(float(stats["max"]))), 4)
