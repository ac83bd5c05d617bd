"""The metrics of one run (docs/recording.md; the module docstring of
`scalf_tools.evaluation.analyze` lists them), from its `RunData` (no rclpy).

A metric returns (value, '') or (None, why it is null); `compute_metrics` runs them all.
"""

from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from scalf_tools.evaluation.criteria import (FALL_ANGLE_DEG, FALL_HEIGHT, FLIGHT_THRESHOLD,
                                             fall_criteria, fall_events, flight_phases,
                                             sample_period)
from scalf_tools.evaluation.run_data import RunData, command_reference, no_pose_reason, pose_of

GAIT_NAMES = {0: "stand", 1: "trot", 2: "flying_trot", 3: "auto"}


def stats(x: np.ndarray, scale: float = 1.0) -> dict[str, float] | None:
    """mean, std, min, max, max_abs, rms of a 1-D array (None if empty)."""
    x = np.asarray(x, dtype=float) * scale
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    return {"mean": float(x.mean()), "std": float(x.std()), "min": float(x.min()),
            "max": float(x.max()), "max_abs": float(np.abs(x).max()),
            "rms": float(np.sqrt(np.mean(x * x))), "n": int(x.size)}


def dist_stats(x: np.ndarray, scale: float = 1.0) -> dict[str, float] | None:
    """count, mean, median, p95, p99, max of a 1-D array of durations (None if empty)."""
    x = np.asarray(x, dtype=float) * scale
    x = x[np.isfinite(x)]
    if x.size == 0:
        return None
    return {"n": int(x.size), "mean": float(x.mean()), "median": float(np.median(x)),
            "p95": float(np.percentile(x, 95)), "p99": float(np.percentile(x, 99)),
            "min": float(x.min()), "max": float(x.max())}


# ---------------------------------------------------------------------------- metrics
def metric_distance(run: RunData) -> tuple[Any, str]:
    """Horizontal path length and net displacement."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    xy = p.pos[:, :2]
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1) if len(xy) > 1 else np.zeros(0)
    return {"source": p.topic, "path_length_m": float(steps.sum()),
            "net_displacement_m": float(np.linalg.norm(xy[-1] - xy[0])),
            "duration_s": float(p.t[-1] - p.t[0])}, ""


def metric_segments(run: RunData, window: float = 5.0) -> tuple[Any, str]:
    """Mean speed per segment of constant command and gait (else fixed windows)."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    t = p.t
    vel = p.velocity_yaw_frame()
    ref = command_reference(run)
    cuts = {0}
    key = np.zeros((len(t), 0))
    how = f"fixed {window:g} s windows (no /cmd_vel or /gait_state)"
    if ref is not None or run.gait is not None:
        parts = []
        if ref is not None:
            parts.append(ref.at(t))
        if run.gait is not None:
            parts.append(run.gait.at(t))
        key = np.column_stack(parts)
        change = np.any(np.abs(np.diff(key, axis=0)) > 1e-9, axis=1)
        cuts |= set((np.flatnonzero(change) + 1).tolist())
        how = "constant " + " and ".join(
            ([f"command ({ref.topic})"] if ref is not None else []) +
            (["gait (/gait_state)"] if run.gait is not None else []))
    else:
        n_win = int(math.floor((t[-1] - t[0]) / window)) if window > 0 else 0
        for k in range(1, n_win + 1):
            cuts.add(int(np.searchsorted(t, t[0] + k * window)))
    bounds = sorted(c for c in cuts if c < len(t)) + [len(t)]
    segs = []
    for a, b in zip(bounds[:-1], bounds[1:]):
        if b - a < 1:
            continue
        v = vel[a:b]
        seg = {"t_start": float(t[a]), "t_end": float(t[b - 1]),
               "mean_speed_mps": float(np.mean(np.hypot(v[:, 0], v[:, 1]))),
               "mean_vx_mps": float(v[:, 0].mean()), "mean_vy_mps": float(v[:, 1].mean()),
               "mean_yaw_rate_radps": float(v[:, 2].mean()),
               "path_length_m": float(np.linalg.norm(np.diff(p.pos[a:b, :2], axis=0),
                                                     axis=1).sum()) if b - a > 1 else 0.0}
        if ref is not None:
            c = ref.at(t[a:a + 1])[0]
            seg["command"] = {"vx": float(c[0]), "vy": float(c[1]), "yaw_rate": float(c[2])}
        if run.gait is not None:
            seg["gait"] = GAIT_NAMES.get(int(run.gait.at(t[a:a + 1])[0, 0]), "unknown")
        segs.append(seg)
    return {"source": p.topic, "split_by": how, "segments": segs}, ""


def metric_velocity_tracking(run: RunData) -> tuple[Any, str]:
    """Tracking error of vx, vy (yaw frame) and yaw rate against every reference."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    if not run.refs:
        return None, "no velocity reference: no /cmd_vel, /gait_state or /leg_targets"
    vel = p.velocity_yaw_frame()
    out: dict[str, Any] = {"source": p.topic}
    for name, ref in run.refs.items():
        mask = p.t >= ref.t[0] if name != "/cmd_vel" else np.ones(len(p.t), bool)
        err = vel[mask] - ref.at(p.t[mask])
        out[name] = {axis: stats(err[:, i]) for i, axis in enumerate(("vx", "vy", "yaw_rate"))}
        out[name]["note"] = ("error = actual - reference; reference held until the next "
                             "message" + (", zero before the first" if name == "/cmd_vel"
                                          else ", from its first message"))
    return out, ""


def metric_attitude(run: RunData) -> tuple[Any, str]:
    """Roll, pitch [deg] and height [m] statistics."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    rpy = p.rpy
    return {"source": p.topic, "roll_deg": stats(rpy[:, 0], 180 / math.pi),
            "pitch_deg": stats(rpy[:, 1], 180 / math.pi), "height_m": stats(p.pos[:, 2])}, ""


def metric_falls(run: RunData, height: float = FALL_HEIGHT,
                 angle_deg: float = FALL_ANGLE_DEG) -> tuple[Any, str]:
    """Intervals in which the torso is below `height` or tilted beyond `angle_deg`."""
    p = pose_of(run)
    if p is None:
        return None, no_pose_reason()
    events = fall_events(p.t, p.pos[:, 2], p.rpy, height, angle_deg)
    return {"source": p.topic, "count": len(events), "fell": bool(events), "events": events,
            "criteria": fall_criteria(height, angle_deg)}, ""


def metric_falls_detected(run: RunData) -> tuple[Any, str]:
    """Falls the gait FSM detected and latched (/gait_state `fallen`), by its own estimate;
    `falls` is the ground-truth judgement."""
    if run.fall_detections is None:
        return None, "no /gait_state in the bag"
    return {"source": "/gait_state", "count": len(run.fall_detections),
            "events": run.fall_detections}, ""


def metric_flight(run: RunData, threshold: float = FLIGHT_THRESHOLD) -> tuple[Any, str]:
    """Flight phases from the foot normal forces."""
    if run.contacts_fz is None or len(run.contacts_fz) == 0:
        return None, "no /foot_contacts in the bag"
    t = run.contacts_t
    dt = sample_period(t)
    phases = flight_phases(t, run.contacts_fz, threshold)
    dur = np.array([d for _, d in phases])
    span = float(t[-1] - t[0] + dt) if len(t) else 0.0
    return {"threshold_N": threshold, "count": len(phases),
            "durations_s": dist_stats(dur), "total_s": float(dur.sum()),
            "fraction_of_time": float(dur.sum() / span) if span > 0 else 0.0,
            "phases": [{"t_start": t0, "duration_s": d} for t0, d in phases[:200]],
            "definition": f"all four /foot_contacts force.z < {threshold:g} N; a phase of n "
                          f"ticks lasts n * {dt:g} s"}, ""


def _wrap(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


def metric_estimator(run: RunData) -> tuple[Any, str]:
    """/odom against /ground_truth/odom at equal stamps."""
    if run.gt is None or run.est is None:
        missing = [t for t, p in (("/ground_truth/odom", run.gt), ("/odom", run.est))
                   if p is None]
        return None, f"needs /odom and /ground_truth/odom; missing {missing}"
    common, ie, ig = np.intersect1d(run.est.stamp, run.gt.stamp, return_indices=True)
    if common.size == 0:
        return None, "/odom and /ground_truth/odom share no stamp"
    e, g = run.est, run.gt
    dp = e.pos[ie] - g.pos[ig]
    dv = e.v_body[ie] - g.v_body[ig]
    da = np.degrees(_wrap(e.rpy[ie] - g.rpy[ig]))
    out = {"matched": int(common.size), "t_start": float(common[0] * 1e-9),
           "t_end": float(common[-1] * 1e-9),
           "position_m": {a: dict(stats(dp[:, i]), final=float(dp[-1, i]))
                          for i, a in enumerate("xyz")},
           "horizontal_error_final_m": float(np.hypot(dp[-1, 0], dp[-1, 1])),
           "velocity_body_mps": {a: stats(dv[:, i]) for i, a in enumerate("xyz")},
           "attitude_deg": {a: stats(da[:, i]) for i, a in enumerate(("roll", "pitch", "yaw"))},
           "note": "error = /odom - /ground_truth/odom; velocities are base_link twists"}
    return out, ""


def metric_qp(run: RunData) -> tuple[Any, str]:
    """QP solve time statistics from /force_distribution."""
    if run.fd is None or len(run.fd["t"]) == 0:
        return None, "no /force_distribution in the bag"
    st = run.fd["status"]
    ran = st != 2  # STATUS_NO_STANCE: no QP that tick
    return {"solve_time_us": dist_stats(run.fd["solve_time"][ran], 1e6),
            "status_counts": {"solved": int(np.sum(st == 0)), "fallback": int(np.sum(st == 1)),
                              "no_stance": int(np.sum(st == 2))},
            "fallback_count_final": int(run.fd["fallback_count"][-1]),
            "ticks": int(len(st))}, ""


def _pairs(a: dict[int, list[int]], b: dict[int, list[int]], shift: int = 0
           ) -> np.ndarray:
    """Publish-time differences b[stamp + shift] - a[stamp] over stamps published once."""
    out = []
    for stamp, pa in a.items():
        pb = b.get(stamp + shift)
        if pb is None or len(pa) != 1 or len(pb) != 1:
            continue
        out.append(pb[0] - pa[0])
    return np.array(out, dtype=float)


def metric_latency(run: RunData) -> tuple[Any, str]:
    """Wall-clock latencies of the control loop from publish times (see module docstring)."""
    if not run.topics.get("/joint_states"):
        return None, "no /joint_states in the bag"
    if not run.wall_publish_times:
        return None, ("the bag has no publication wall times (MCAP publish_time is not a "
                      "wall clock, e.g. a bag written by rosbags): record with "
                      "`scalf_tools record`")
    js = dict(run.pub_times["/joint_states"])
    js.pop(min(js))  # the sim waits at its first tick (re-sending it) for the first command
    stamps = sorted(js)
    period = int(np.median(np.diff(stamps))) if len(stamps) > 1 else 0
    odom, cmd, clk = (run.pub_times.get(t) for t in ("/odom", "/joint_commands", "/clock"))
    out: dict[str, Any] = {"definition": (
        "wall time between DDS source timestamps of the publications of one tick (same host "
        "clock); the first tick and ticks published more than once (the sim re-sends a tick "
        "while it waits for a command) are skipped; sim-time latency is zero in lockstep by "
        "construction")}
    reasons = []
    if odom:
        out["joint_states_to_odom_ms"] = dist_stats(_pairs(js, odom), 1e-6)
    else:
        reasons.append("no /odom")
    if cmd:
        out["joint_states_to_joint_commands_ms"] = dist_stats(_pairs(js, cmd), 1e-6)
        out["joint_commands_to_next_joint_states_ms"] = dist_stats(
            _pairs(cmd, js, period), 1e-6)
        if odom:
            out["odom_to_joint_commands_ms"] = dist_stats(_pairs(odom, cmd), 1e-6)
    else:
        reasons.append("no /joint_commands")
    src = clk or js
    wall = _pairs(src, src, period)
    out["tick_wall_period_ms"] = dist_stats(wall, 1e-6)
    if wall.size and period:
        out["control_period_ms"] = period * 1e-6
        out["real_time_factor"] = float(period / np.mean(wall))
    if reasons:
        out["missing"] = reasons
    return out, ""


METRICS: dict[str, Callable[..., tuple[Any, str]]] = {
    "distance": metric_distance,
    "segments": metric_segments,
    "velocity_tracking": metric_velocity_tracking,
    "attitude": metric_attitude,
    "falls": metric_falls,
    "falls_detected": metric_falls_detected,
    "flight_phases": metric_flight,
    "estimator_error": metric_estimator,
    "qp_solve_time": metric_qp,
    "control_loop_latency": metric_latency,
}


def compute_metrics(run: RunData, flight_threshold: float = FLIGHT_THRESHOLD,
                    segment_window: float = 5.0) -> dict[str, Any]:
    """All metrics: {'metrics': {...}, 'null_reasons': {...}}."""
    kwargs = {"flight_phases": {"threshold": flight_threshold},
              "segments": {"window": segment_window}}
    metrics: dict[str, Any] = {}
    reasons: dict[str, str] = {}
    for name, fn in METRICS.items():
        try:
            value, reason = fn(run, **kwargs.get(name, {}))
        except Exception as exc:  # noqa: BLE001 - one bad metric must not lose the others
            value, reason = None, f"failed: {type(exc).__name__}: {exc}"
        metrics[name] = value
        if value is None:
            reasons[name] = reason
    return {"metrics": metrics, "null_reasons": reasons}
