"""Survival maps (PNG) and the summary table (Markdown) of a sweep's rows."""

from __future__ import annotations

from collections import defaultdict
from pathlib import Path
from typing import Any


def survival_grid(rows: list[dict[str, Any]], x: str, y: str | None
                  ) -> tuple[list[Any], list[Any], dict[tuple[Any, Any], tuple[int, int]]]:
    """Survived and total points per (x value, y value), over every other axis; rows with
    status error count as points that did not survive, invalid points (a precondition
    failed: the stimulus did not happen) are left out."""
    cells: dict[tuple[Any, Any], list[int]] = defaultdict(lambda: [0, 0])
    for r in rows:
        if r.get("status") == "ok" and r.get("valid") is False:
            continue
        key = (r.get(x), r.get(y) if y else None)
        cells[key][0] += bool(r.get("survived")) and r.get("status") == "ok"
        cells[key][1] += 1
    xs = sorted({k[0] for k in cells}, key=_sort_key)
    ys = sorted({k[1] for k in cells}, key=_sort_key)
    return xs, ys, {k: (v[0], v[1]) for k, v in cells.items()}


def _sort_key(v: Any) -> tuple[int, Any]:
    return (0, v) if isinstance(v, (int, float)) else (1, str(v))


def plot_map(rows: list[dict[str, Any]], x: str, y: str | None, title: str, path: Path,
             units: dict[str, str] | None = None) -> Path:
    """A heatmap of the survival fraction over x (and y), each cell labelled survived/total;
    `units` labels the axes."""
    units = units or {}
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    xs, ys, cells = survival_grid(rows, x, y)
    frac = np.full((len(ys), len(xs)), np.nan)
    for (xv, yv), (ok, n) in cells.items():
        frac[ys.index(yv), xs.index(xv)] = ok / n if n else np.nan
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * len(xs), 1.4 + 0.6 * max(len(ys), 1)),
                           dpi=110)
    im = ax.imshow(frac, origin="lower", aspect="auto", vmin=0.0, vmax=1.0, cmap="RdYlGn")
    for (xv, yv), (ok, n) in cells.items():
        ax.text(xs.index(xv), ys.index(yv), f"{ok}/{n}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_xlabel(f"{x} [{units[x]}]" if units.get(x) else x)
    if y:
        ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v)
                                       for v in ys])
        ax.set_ylabel(f"{y} [{units[y]}]" if units.get(y) else y)
    else:
        ax.set_yticks([])
    fig.colorbar(im, ax=ax, label="survived fraction")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path)
    plt.close(fig)
    return path


def summary_markdown(name: str, rows: list[dict[str, Any]], axes: list[str],
                     maps: list[tuple[str, str | None]], info: dict[str, Any]) -> str:
    """The summary table: counts, wall time, engine overhead, survival per axis value and the
    map tables."""
    ok = [r for r in rows if r.get("status") == "ok"]
    lines = [f"# Sweep {name}", "",
             f"- base scenario: {info.get('scenario', '?')}",
             f"- points: {len(rows)} of {info.get('points', len(rows))}; ok {len(ok)}, "
             f"error {len(rows) - len(ok)}; survived {sum(bool(r.get('survived')) for r in ok)},"
             f" every check passed {sum(bool(r.get('passed')) for r in ok)}",
             f"- survival: {info.get('survival') or 'every check of the base scenario'}; "
             f"preconditions: {', '.join(info.get('preconditions') or []) or 'none'}; invalid "
             f"points (a precondition failed, left out of the maps): "
             f"{sum(r.get('valid') is False for r in ok)}",
             f"- engine overhead per task {info.get('overhead_s', float('nan')):.3f} s (the "
             "gaps between one task's end and the next one's start on the same worker)"]
    for i, run in enumerate(info.get("runs") or []):
        lines.append(f"- run {i + 1}: {run.get('engine', '?')}, {run.get('workers', '?')} "
                     f"workers, {run.get('ran', 0)} points in {run.get('wall_s') or 0.0:.1f} s "
                     f"wall ({run.get('task_s') or 0.0:.1f} s inside the workers)")
    lines.append("")
    for ax in axes:
        xs, _, cells = survival_grid(rows, ax, None)
        cols = " | ".join(f"{v:g}" if isinstance(v, float) else str(v) for v in xs)
        vals = " | ".join("{}/{}".format(*cells[(v, None)]) for v in xs)
        lines += [f"Survived by {ax}:", "", f"| {ax} | {cols} |",
                  "|---" * (len(xs) + 1) + "|", f"| survived | {vals} |", ""]
    for x, y in maps:
        if not y:
            continue
        xs, ys, cells = survival_grid(rows, x, y)
        lines += [f"Survived, {y} (rows) x {x} (columns):", "",
                  f"| {y} \\ {x} | " + " | ".join(f"{v:g}" if isinstance(v, float) else str(v)
                                                   for v in xs) + " |",
                  "|---" * (len(xs) + 1) + "|"]
        for yv in ys:
            lines.append(f"| {yv:g} | " if isinstance(yv, float) else f"| {yv} | ")
            lines[-1] += " | ".join("{}/{}".format(*cells[(xv, yv)]) if (xv, yv) in cells
                                    else "-" for xv in xs) + " |"
        lines.append("")
    return "\n".join(lines)


def engine_overhead(rows: list[dict[str, Any]]) -> float:
    """Mean gap [s] between a task's end and the next task's start on the same worker."""
    by_worker: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for r in rows:
        if r.get("worker") and r.get("started_at") is not None and r.get("finished_at"):
            by_worker[str(r["worker"])].append((float(r["started_at"]),
                                                float(r["finished_at"])))
    gaps = []
    for spans in by_worker.values():
        spans.sort()
        gaps += [b[0] - a[1] for a, b in zip(spans, spans[1:]) if b[0] >= a[1]]
    return sum(gaps) / len(gaps) if gaps else float("nan")
