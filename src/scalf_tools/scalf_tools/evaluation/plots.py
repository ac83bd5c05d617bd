"""The PNG plots of one run, from its `RunData` (no rclpy; matplotlib, Agg)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from scalf_tools.evaluation.criteria import (FALL_ANGLE_DEG, FALL_HEIGHT, FLIGHT_THRESHOLD,
                                             flight_mask, intervals, sample_period)
from scalf_tools.evaluation.metrics import metric_falls
from scalf_tools.evaluation.run_data import (RunData, Step, command_reference, no_pose_reason,
                                             pose_of)

LEG_NAMES = ("RF", "LF", "RH", "LH")


def _fig(rows: int, title: str, height: float = 2.2, sharex: bool = True):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(rows, 1, figsize=(10, 0.9 + height * rows), sharex=sharex,
                             squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


def _save(fig: Any, path: Path) -> str:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return str(path)


def _shade(ax: Any, t: np.ndarray, mask: np.ndarray, dt: float, label: str | None = None,
           color: str = "tab:orange") -> None:
    for k, (a, b) in enumerate(intervals(mask)):
        ax.axvspan(t[a], t[b] + dt, color=color, alpha=0.25, lw=0,
                   label=label if k == 0 else None)


def _step_xy(ref: Step, i: int, t0: float, t1: float) -> tuple[np.ndarray, np.ndarray]:
    """x, y of a held reference drawn as steps from t0 to t1 (zero before its first value
    for /cmd_vel, as the metrics assume; other references start at their first value)."""
    t, v = ref.t, ref.value[:, i]
    if ref.topic == "/cmd_vel" and t0 < t[0]:
        t, v = np.concatenate([[t0], t]), np.concatenate([[0.0], v])
    return np.concatenate([t, [max(t1, t[-1])]]), np.concatenate([v, [v[-1]]])


def plot_speed(run: RunData, out: Path) -> tuple[str | None, str]:
    """vx, vy, yaw rate of the torso against the references."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    vel = p.velocity_yaw_frame()
    fig, axes = _fig(3, f"Speed vs command ({p.topic}, yaw-aligned frame)")
    labels = ("vx [m/s]", "vy [m/s]", "yaw rate [rad/s]")
    for i, ax in enumerate(axes):
        ax.plot(p.t, vel[:, i], lw=0.8, label=f"actual ({p.topic})")
        if run.est is not None and p is not run.est:
            ax.plot(run.est.t, run.est.velocity_yaw_frame()[:, i], lw=0.6, alpha=0.7,
                    label="estimate (/odom)")
        for name, ref in run.refs.items():
            ax.step(*_step_xy(ref, i, p.t[0], p.t[-1]), where="post", lw=1.2, label=name)
        ax.set_ylabel(labels[i])
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "speed_vs_command.png"), ""


def plot_forces(run: RunData, out: Path, threshold: float) -> tuple[str | None, str]:
    """Foot normal forces with the flight phases shaded (paper Fig. 11): speed and gait on
    top, the forces of the whole run, and a 2 s zoom on the middle flight phase."""
    if run.contacts_fz is None or len(run.contacts_fz) == 0:
        return None, "no /foot_contacts in the bag"
    t, fz = run.contacts_t, run.contacts_fz
    dt = sample_period(t)
    fly = flight_mask(fz, threshold)
    phases = intervals(fly)
    p = pose_of(run)
    rows = 1 + (p is not None) + bool(phases)
    fig, axes = _fig(rows, f"Foot vertical forces; shaded: flight, all four Fz < {threshold:g} "
                     f"N ({len(phases)} phases)", height=2.6, sharex=False)
    if p is not None:
        axes[1].sharex(axes[0])
    styles = {0: ("tab:red", "-"), 3: ("tab:orange", "--"), 1: ("tab:blue", "-"),
              2: ("tab:cyan", "--")}

    def forces(ax: Any, sel: slice) -> None:
        for i in (1, 2, 0, 3):  # G1 = {LF, RH}, then G2 = {RF, LH}
            color, ls = styles[i]
            grp = "G1" if i in (1, 2) else "G2"
            ax.plot(t[sel], fz[sel, i], color=color, ls=ls, lw=0.9,
                    label=f"{LEG_NAMES[i]} ({grp})")
        _shade(ax, t[sel], fly[sel], dt, label="flight")
        ax.set_ylabel("Fz [N]")
        ax.grid(alpha=0.3)

    k = 0
    if p is not None:
        vel = p.velocity_yaw_frame()
        ax0 = axes[0]
        ax0.plot(p.t, vel[:, 0], lw=0.9, label=f"vx ({p.topic})")
        ref = command_reference(run)
        if ref is not None:
            ax0.step(*_step_xy(ref, 0, p.t[0], p.t[-1]), where="post",
                     label=f"vx command ({ref.topic})")
        if run.gait is not None:
            ax2 = ax0.twinx()
            ax2.step(*_step_xy(run.gait, 0, p.t[0], p.t[-1]), where="post", color="gray",
                     lw=0.8, label="gait")
            ax2.set_yticks([0, 1, 2], ["stand", "trot", "flying"])
            ax2.set_ylim(-0.3, 2.3)
        ax0.set_ylabel("vx [m/s]")
        ax0.grid(alpha=0.3)
        ax0.legend(loc="upper left", fontsize=8)
        _shade(ax0, t, fly, dt)
        k = 1
    forces(axes[k], slice(None))
    axes[k].legend(loc="upper right", fontsize=8, ncol=5)
    if phases:
        mid = t[phases[len(phases) // 2][0]]
        t0 = max(t[0], mid - 1.0)
        sel = (t >= t0) & (t <= t0 + 2.0)
        ax = axes[k + 1]
        forces(ax, slice(int(np.argmax(sel)), int(len(sel) - np.argmax(sel[::-1]))))
        ax.set_title(f"zoom {t0:.2f} - {t0 + 2.0:.2f} s", fontsize=9)
        ax.set_xlim(t0, t0 + 2.0)
        for a in axes[:k + 1]:
            a.axvspan(t0, t0 + 2.0, color="gray", alpha=0.08, lw=0)
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "foot_forces.png"), ""


def plot_attitude(run: RunData, out: Path) -> tuple[str | None, str]:
    """Roll, pitch and height against time, with the fall limits."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    rpy = np.degrees(p.rpy)
    fig, axes = _fig(3, f"Attitude and height ({p.topic})")
    for i, (ax, name) in enumerate(zip(axes[:2], ("roll", "pitch"))):
        ax.plot(p.t, rpy[:, i], lw=0.9, label=p.topic)
        if run.est is not None and p is not run.est:
            ax.plot(run.est.t, np.degrees(run.est.rpy[:, i]), lw=0.6, alpha=0.7,
                    label="/odom")
        lim = max(5.0, 1.2 * float(np.abs(rpy[:, i]).max()))
        if lim >= FALL_ANGLE_DEG:
            for s in (-1, 1):
                ax.axhline(s * FALL_ANGLE_DEG, color="r", ls=":", lw=1)
        ax.set_ylabel(f"{name} [deg]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[2].plot(p.t, p.pos[:, 2], lw=0.9)
    axes[2].axhline(FALL_HEIGHT, color="r", ls=":", lw=1, label=f"fall: z < {FALL_HEIGHT} m")
    axes[2].set_ylabel("height z [m]")
    axes[2].set_xlabel("sim time [s]")
    axes[2].legend(loc="lower right", fontsize=8)
    axes[2].grid(alpha=0.3)
    falls, _ = metric_falls(run)
    for ev in (falls or {}).get("events", []):
        for ax in axes:
            ax.axvspan(ev["t_start"], ev["t_end"], color="r", alpha=0.15, lw=0)
    return _save(fig, out / "attitude.png"), ""


def commanded_path(ref: Step, t: np.ndarray, x0: float, y0: float, yaw0: float
                   ) -> np.ndarray:
    """(N, 2) path obtained by integrating the held command from the start pose."""
    c = ref.at(t)
    dt = np.diff(t, prepend=t[0])
    yaw = yaw0 + np.cumsum(c[:, 2] * dt)
    vx = np.cos(yaw) * c[:, 0] - np.sin(yaw) * c[:, 1]
    vy = np.sin(yaw) * c[:, 0] + np.cos(yaw) * c[:, 1]
    return np.column_stack([x0 + np.cumsum(vx * dt), y0 + np.cumsum(vy * dt)])


def plot_path(run: RunData, out: Path) -> tuple[str | None, str]:
    """x-y path of the torso against the commanded path (paper Fig. 7)."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(p.pos[:, 0], p.pos[:, 1], lw=1.2, label=f"actual ({p.topic})")
    if run.est is not None and p is not run.est:
        ax.plot(run.est.pos[:, 0], run.est.pos[:, 1], lw=0.8, ls="--", label="estimate (/odom)")
    ref = command_reference(run) or run.refs.get("/leg_targets")
    title = "x-y path"
    if ref is not None:
        cp = commanded_path(ref, p.t, p.pos[0, 0], p.pos[0, 1], p.rpy[0, 2])
        ax.plot(cp[:, 0], cp[:, 1], color="k", ls=":", lw=1.2,
                label=f"commanded (integrated {ref.topic})")
        title += " vs commanded path"
    else:
        title += " (no command in the bag)"
    ax.plot(p.pos[0, 0], p.pos[0, 1], "go", label="start")
    ax.plot(p.pos[-1, 0], p.pos[-1, 1], "rs", label="end")
    xy = p.pos[:, :2] if ref is None else np.vstack([p.pos[:, :2], cp])
    half = 0.55 * max(float(np.ptp(xy[:, 0])), float(np.ptp(xy[:, 1])), 0.05)
    cx, cy = (xy.max(axis=0) + xy.min(axis=0)) / 2
    ax.set_xlim(cx - half, cx + half)
    ax.set_ylim(cy - half, cy + half)
    ax.set_aspect("equal", adjustable="box")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, out / "path_xy.png"), ""


def plot_estimator(run: RunData, out: Path) -> tuple[str | None, str]:
    """Estimate against ground truth: position, body velocity, attitude."""
    if run.gt is None or run.est is None:
        return None, "needs /odom and /ground_truth/odom"
    g, e = run.gt, run.est
    fig, axes = _fig(4, "Estimator (/odom, dashed) vs ground truth (/ground_truth/odom, solid)")
    colors = ("tab:red", "tab:green", "tab:blue")
    for i, a in enumerate("xyz"):
        axes[0].plot(g.t, g.pos[:, i], color=colors[i], lw=1.0, label=a)
        axes[0].plot(e.t, e.pos[:, i], color=colors[i], lw=1.0, ls="--")
        axes[1].plot(g.t, g.v_body[:, i], color=colors[i], lw=0.9, label=f"v{a}")
        axes[1].plot(e.t, e.v_body[:, i], color=colors[i], lw=0.8, ls="--")
    grpy, erpy = np.degrees(g.rpy), np.degrees(e.rpy)
    for i, a in enumerate(("roll", "pitch", "yaw")):
        axes[2].plot(g.t, grpy[:, i], color=colors[i], lw=1.0, label=a)
        axes[2].plot(e.t, erpy[:, i], color=colors[i], lw=1.0, ls="--")
    common, ie, ig = np.intersect1d(e.stamp, g.stamp, return_indices=True)
    for i, a in enumerate("xyz"):
        axes[3].plot(common * 1e-9, 100 * (e.pos[ie, i] - g.pos[ig, i]), color=colors[i],
                     lw=0.9, label=f"{a} error")
    for ax, lab in zip(axes, ("position [m]", "velocity base_link [m/s]", "attitude [deg]",
                              "position error [cm]")):
        ax.set_ylabel(lab)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper right", fontsize=8, ncol=3)
    axes[-1].set_xlabel("sim time [s]")
    return _save(fig, out / "estimator_vs_ground_truth.png"), ""


def make_plots(run: RunData, out: Path, flight_threshold: float = FLIGHT_THRESHOLD
               ) -> tuple[dict[str, str | None], dict[str, str]]:
    """Every plot; ({name: path or None}, {name: reason it is missing})."""
    makers = {"speed_vs_command": lambda: plot_speed(run, out),
              "foot_forces": lambda: plot_forces(run, out, flight_threshold),
              "attitude": lambda: plot_attitude(run, out),
              "path_xy": lambda: plot_path(run, out),
              "estimator_vs_ground_truth": lambda: plot_estimator(run, out)}
    paths: dict[str, str | None] = {}
    reasons: dict[str, str] = {}
    for name, make in makers.items():
        try:
            paths[name], why = make()
        except Exception as exc:  # noqa: BLE001 - one bad plot must not lose the others
            paths[name], why = None, f"failed: {type(exc).__name__}: {exc}"
        if paths[name] is None:
            reasons[name] = why
    return paths, reasons
