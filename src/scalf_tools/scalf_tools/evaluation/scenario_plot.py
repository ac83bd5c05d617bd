"""The scenario overview plot (DIR/scenario.png): speed, attitude, height and gait over sim
time with the scenario's events marked (no rclpy)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from scalf_tools.scenario.model import GAIT_NAMES, Scenario


def plot_scenario(run: Any, sc: Scenario, out: Path) -> str | None:
    """Write out/scenario.png from run_data.RunData; return its path (None: no pose)."""
    p = run.gt if run.gt is not None else run.est
    if p is None:
        return None
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True)
    fig.suptitle(f"scenario {sc.name}: {sc.paper.get('section', '')} "
                 f"{sc.paper.get('claim', '')}".strip(), fontsize=10)
    v = p.velocity_yaw_frame()
    ax = axes[0]
    ax.plot(p.t, v[:, 0], lw=0.9, label="vx (yaw frame)")
    ax.plot(p.t, v[:, 1], lw=0.9, label="vy (yaw frame)")
    ax.plot(p.t, v[:, 2], lw=0.9, label="yaw rate [rad/s]")
    ref = run.refs.get("/gait_state.cmd_vel")
    if ref is not None:
        c = ref.at(p.t)
        ax.plot(p.t, c[:, 0], "k--", lw=0.8, label="vx limited command")
        ax.plot(p.t, c[:, 1], "k:", lw=0.8, label="vy limited command")
    ax.set_ylabel("velocity [m/s]")
    ax.legend(fontsize=7, ncol=5, loc="upper left")
    rpy = np.degrees(p.rpy)
    axes[1].plot(p.t, rpy[:, 0], lw=0.9, label="roll")
    axes[1].plot(p.t, rpy[:, 1], lw=0.9, label="pitch")
    axes[1].set_ylabel("attitude [deg]")
    axes[1].legend(fontsize=7, loc="upper left")
    axes[2].plot(p.t, p.pos[:, 2], lw=0.9, label="z")
    axes[2].set_ylabel("height [m]")
    if run.gait is not None:
        axes[3].step(run.gait.t, run.gait.value[:, 0], where="post", lw=1.0)
        axes[3].set_yticks(list(GAIT_NAMES), list(GAIT_NAMES.values()))
    axes[3].set_ylabel("gait")
    axes[3].set_xlabel("sim time [s]")
    for e in sc.events:
        for a in axes:
            a.axvline(e.t, color="grey", lw=0.6, ls=":")
        axes[0].annotate(e.describe(), (e.t, 1.0), xycoords=("data", "axes fraction"),
                         fontsize=6, rotation=90, va="top", ha="right", color="grey")
    for a in axes:
        a.grid(alpha=0.3)
    fig.tight_layout()
    path = out / "scenario.png"
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return str(path)
