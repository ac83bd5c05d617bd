"""Plain-text tables and values of scenario reports and docs/results.md (no rclpy)."""

from __future__ import annotations

from typing import Any

from scalf_tools.evaluation.checks import CheckResult


def format_value(v: Any, unit: str = "") -> str:
    """Value for tables: 3 significant decimals for floats, lists joined by arrows."""
    if v is None:
        return "n/a"
    if isinstance(v, list):
        return " -> ".join(str(x) for x in v)
    if unit in ("falls", "phases") and isinstance(v, (int, float)) and float(v).is_integer():
        return str(int(v))
    if isinstance(v, str):
        return v
    if isinstance(v, float):
        txt = f"{v:.3f}" if abs(v) < 100 else f"{v:.1f}"
    else:
        txt = str(v)
    return f"{txt} {unit}".strip() if unit and unit not in ("falls", "phases") else txt


def check_table(results: list[CheckResult]) -> str:
    """Plain-text summary table of check results."""
    rows = [("check", "measured", "limit", "paper", "result")]
    for r in results:
        lim = (" -> ".join(r.limit) if isinstance(r.limit, list)
               else f"{r.comparison} {format_value(r.limit, r.unit)}")
        rows.append((r.name, format_value(r.value, r.unit), lim,
                     "" if r.paper is None else str(r.paper), "PASS" if r.passed else "FAIL"))
    w = [max(len(row[i]) for row in rows) for i in range(5)]
    return "\n".join("  ".join(c.ljust(w[i]) for i, c in enumerate(row)).rstrip()
                     for row in rows)


def segment_table(metrics: dict[str, Any]) -> str:
    """Per segment of constant command and gait: times, gait, command, mean speeds."""
    segs = ((metrics.get("segments") or {}).get("segments")) or []
    rows = [("from [s]", "to [s]", "gait", "cmd vx", "mean vx", "mean vy", "path [m]")]
    for g in segs:
        if g["t_end"] - g["t_start"] < 0.2:
            continue   # the FSM's rate limiter: a new segment every tick of a ramp
        rows.append((f"{g['t_start']:.1f}", f"{g['t_end']:.1f}", g.get("gait", ""),
                     f"{g.get('command', {}).get('vx', 0.0):.2f}", f"{g['mean_vx_mps']:.2f}",
                     f"{g['mean_vy_mps']:.2f}", f"{g['path_length_m']:.1f}"))
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.rjust(w[i]) if i != 2 else c.ljust(w[i])
                               for i, c in enumerate(r)) for r in rows)
