"""Bag analysis: metrics as JSON and PNG plots of one run (no rclpy; built on rosbags).

`scripts/analyze.sh BAG [--out DIR]` = `python -m scalf_tools.analyze BAG [--out DIR]`.
Writes DIR/metrics.json (default DIR: `<bag>_analysis`) and DIR/*.png.

What is measured (docs/recording.md has the long form):

- Poses: /ground_truth/odom (the truth, preferred) else /odom. Time is the header stamp
  (sim time); repeated stamps (the sim re-sends tick 0 while it waits) count once.
- distance: horizontal path length and net displacement of the torso.
- segments: the run is cut where the command (/cmd_vel, else /gait_state.cmd_vel) or the
  gait (/gait_state) changes, else into `--segment` s windows; per segment the mean speed and
  mean vx, vy (yaw-aligned frame) and yaw rate.
- velocity_tracking: actual vx, vy (yaw-aligned body frame) and yaw rate against each
  reference present: /cmd_vel (held until the next message, zero before the first),
  /gait_state.cmd_vel (the FSM's clamped command), /leg_targets vx, vy, yaw_rate (planned).
- attitude: roll, pitch [deg] and torso height z [m] statistics.
- falls: intervals with z < 0.45 m or |roll| or |pitch| > 45 deg (z in the odom frame:
  height above flat ground at z = 0).
- flight_phases: intervals in which all four /foot_contacts normal forces (force.z) are
  below `--flight-threshold` N; count and durations (a phase of n ticks lasts n * dt).
- estimator_error: /odom minus /ground_truth/odom at equal stamps: position, body-frame
  velocity (both twists are in base_link) and roll/pitch/yaw.
- qp_solve_time: /force_distribution.solve_time of the ticks that ran the QP, status counts.
- control_loop_latency: wall-clock time between the publications of one tick's messages,
  from the DDS source timestamps the recorder stores as MCAP publish_time (one host clock):
  /joint_states -> /odom (estimator), /odom -> /joint_commands (controller), /joint_states ->
  /joint_commands (sensor to command), /joint_commands -> next /joint_states (sim step), and
  the wall period of a tick with the real-time factor. In lockstep the sim-time latency is
  zero by construction (the command of tick k carries t_k and is applied at tick k).

A metric whose inputs are missing is null, and `null_reasons` says why; the analysis never
fails because a topic is absent. A truncated or corrupt bag is read as far as it is intact
and `bag.problems` says what was lost.
"""

from __future__ import annotations

import argparse
import json
import math
import struct
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from scalf_tools.bagio import Bag, BagError, open_bag

FALL_HEIGHT = 0.45      # [m] torso below this: fallen (issue 8)
FALL_ANGLE_DEG = 45.0   # [deg] |roll| or |pitch| beyond this: fallen
FLIGHT_THRESHOLD = 1.0  # [N] all four normal forces below this: flight. Sim contact forces
#                         are exactly 0 in the air (tests/integration/test_flying_trot.py uses
#                         the same 1 N); raise it for noisy force sensors.
LEG_NAMES = ("RF", "LF", "RH", "LH")
GAIT_NAMES = {0: "stand", 1: "trot", 2: "flying_trot", 3: "auto"}


# ---------------------------------------------------------------------------- loading
def _stamp(msg: Any) -> int:
    return int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)


def _quat_to_rpy(q_xyzw: np.ndarray) -> np.ndarray:
    """(N, 4) quaternions (x, y, z, w) -> (N, 3) roll, pitch, yaw [rad]."""
    from scipy.spatial.transform import Rotation

    if len(q_xyzw) == 0:
        return np.zeros((0, 3))
    return Rotation.from_quat(q_xyzw).as_euler("xyz")


@dataclass
class Pose:
    """Torso poses and twists of one odometry topic, by unique stamp."""

    topic: str
    t: np.ndarray            # [s] sim time
    stamp: np.ndarray        # [ns]
    pos: np.ndarray          # (N, 3) [m]
    quat: np.ndarray         # (N, 4) x, y, z, w
    v_body: np.ndarray       # (N, 3) [m/s] base_link
    w_body: np.ndarray       # (N, 3) [rad/s] base_link

    @property
    def rpy(self) -> np.ndarray:
        """(N, 3) roll, pitch, yaw [rad]."""
        return _quat_to_rpy(self.quat)

    def velocity_yaw_frame(self) -> np.ndarray:
        """(N, 3): vx, vy in the yaw-aligned frame [m/s] and the world yaw rate [rad/s]."""
        from scipy.spatial.transform import Rotation

        if len(self.t) == 0:
            return np.zeros((0, 3))
        r = Rotation.from_quat(self.quat)
        v_w = r.apply(self.v_body)
        yaw = self.rpy[:, 2]
        c, s = np.cos(yaw), np.sin(yaw)
        vx = c * v_w[:, 0] + s * v_w[:, 1]
        vy = -s * v_w[:, 0] + c * v_w[:, 1]
        wz = r.apply(self.w_body)[:, 2]
        return np.column_stack([vx, vy, wz])


@dataclass
class Step:
    """A piecewise-constant reference: value i holds from t[i] until t[i + 1]."""

    topic: str
    t: np.ndarray            # [s]
    value: np.ndarray        # (N, k)

    def at(self, t: np.ndarray) -> np.ndarray:
        """Sample-and-hold values at times t (zeros before the first message)."""
        idx = np.searchsorted(self.t, t, side="right") - 1
        out = np.zeros((len(t), self.value.shape[1]))
        ok = idx >= 0
        out[ok] = self.value[idx[ok]]
        return out


@dataclass
class RunData:
    """Everything the metrics use, extracted from one bag."""

    bag: Bag
    topics: dict[str, int]
    gt: Pose | None = None
    est: Pose | None = None
    refs: dict[str, Step] = field(default_factory=dict)     # velocity references
    gait: Step | None = None
    contacts_t: np.ndarray | None = None
    contacts_fz: np.ndarray | None = None                   # (N, 4) [N]
    contacts_flag: np.ndarray | None = None                 # (N, 4) bool
    fd: dict[str, np.ndarray] | None = None
    pub_times: dict[str, dict[int, list[int]]] = field(default_factory=dict)
    wall_publish_times: bool = False


def _unique_by_stamp(items: list[tuple[int, Any]]) -> list[tuple[int, Any]]:
    seen: set[int] = set()
    out = []
    for stamp, m in sorted(items, key=lambda x: x[0]):
        if stamp not in seen:
            seen.add(stamp)
            out.append((stamp, m))
    return out


def _load_pose(bag: Bag, topic: str) -> Pose | None:
    if topic not in bag.topics or not bag.topics[topic].count:
        return None
    items = _unique_by_stamp([(_stamp(o), o) for o in
                              (bag.deserialize(m) for m in bag.messages([topic]))])
    if not items:
        return None
    stamp = np.array([s for s, _ in items], dtype=np.int64)
    pos = np.array([[o.pose.pose.position.x, o.pose.pose.position.y, o.pose.pose.position.z]
                    for _, o in items])
    quat = np.array([[o.pose.pose.orientation.x, o.pose.pose.orientation.y,
                      o.pose.pose.orientation.z, o.pose.pose.orientation.w] for _, o in items])
    v = np.array([[o.twist.twist.linear.x, o.twist.twist.linear.y, o.twist.twist.linear.z]
                  for _, o in items])
    w = np.array([[o.twist.twist.angular.x, o.twist.twist.angular.y,
                   o.twist.twist.angular.z] for _, o in items])
    return Pose(topic, stamp * 1e-9, stamp, pos, quat, v, w)


def load_run(bag: Bag, latency_topics: tuple[str, ...] = (
        "/joint_states", "/odom", "/joint_commands", "/clock")) -> RunData:
    """Extract the series the metrics need (absent topics stay None)."""
    topics = {name: info.count for name, info in bag.topics.items()}
    run = RunData(bag=bag, topics=topics)
    run.gt = _load_pose(bag, "/ground_truth/odom")
    run.est = _load_pose(bag, "/odom")
    if topics.get("/cmd_vel"):
        rows = [(m.log_time, bag.deserialize(m)) for m in bag.messages(["/cmd_vel"])]
        run.refs["/cmd_vel"] = Step("/cmd_vel", np.array([t for t, _ in rows]) * 1e-9,
                                    np.array([[o.linear.x, o.linear.y, o.angular.z]
                                              for _, o in rows]))
    if topics.get("/gait_state"):
        rows = _unique_by_stamp([(_stamp(o), o) for o in
                                 (bag.deserialize(m) for m in bag.messages(["/gait_state"]))])
        t = np.array([s for s, _ in rows]) * 1e-9
        run.refs["/gait_state.cmd_vel"] = Step("/gait_state.cmd_vel", t, np.array(
            [[o.cmd_vel.linear.x, o.cmd_vel.linear.y, o.cmd_vel.angular.z] for _, o in rows]))
        run.gait = Step("/gait_state", t, np.array([[o.gait] for _, o in rows], dtype=float))
    if topics.get("/leg_targets"):
        rows = _unique_by_stamp([(_stamp(o), o) for o in
                                 (bag.deserialize(m) for m in bag.messages(["/leg_targets"]))])
        run.refs["/leg_targets"] = Step("/leg_targets", np.array([s for s, _ in rows]) * 1e-9,
                                        np.array([[o.vx, o.vy, o.yaw_rate] for _, o in rows]))
    if topics.get("/foot_contacts"):
        rows = _unique_by_stamp([(_stamp(o), o) for o in (
            bag.deserialize(m) for m in bag.messages(["/foot_contacts"]))])
        run.contacts_t = np.array([s for s, _ in rows]) * 1e-9
        run.contacts_fz = np.array([[f.z for f in o.force] for _, o in rows])
        run.contacts_flag = np.array([list(o.contact) for _, o in rows], dtype=bool)
    if topics.get("/force_distribution"):
        rows = _unique_by_stamp([(_stamp(o), o) for o in (
            bag.deserialize(m) for m in bag.messages(["/force_distribution"]))])
        run.fd = {"t": np.array([s for s, _ in rows]) * 1e-9,
                  "status": np.array([o.status for _, o in rows], dtype=int),
                  "solve_time": np.array([o.solve_time for _, o in rows]),
                  "num_stance": np.array([o.num_stance for _, o in rows], dtype=int),
                  "fallback_count": np.array([o.fallback_count for _, o in rows], dtype=int)}
    run.wall_publish_times = bool(topics.get("/joint_states")) and has_wall_publish_times(
        bag, "/joint_states")
    if run.wall_publish_times:
        for topic in latency_topics:
            if topics.get(topic):
                run.pub_times[topic] = _publish_times_by_stamp(bag, topic)
    return run


def _publish_times_by_stamp(bag: Bag, topic: str) -> dict[int, list[int]]:
    """{header stamp (/clock: its value) [ns]: sorted publish_times [ns]} of a topic."""
    out: dict[int, list[int]] = {}
    for m in bag.raw_messages(topic):
        data = m.data
        if len(data) >= 12 and data[:2] == b"\x00\x01":
            # Little-endian CDR: the header stamp (and Clock.clock) is the first field, right
            # after the 4-byte encapsulation header. Reading it in place is 5x faster than a
            # full deserialization (a 13 s bag: 8 s instead of 50 s to load on this machine).
            sec, nsec = struct.unpack_from("<iI", data, 4)
            stamp = sec * 1_000_000_000 + nsec
        else:
            o = bag.deserialize(m)
            stamp = (int(o.clock.sec) * 1_000_000_000 + int(o.clock.nanosec)
                     if topic == "/clock" else _stamp(o))
        out.setdefault(stamp, []).append(int(m.publish_time or 0))
    for v in out.values():
        v.sort()
    return out


def has_wall_publish_times(bag: Bag, topic: str) -> bool:
    """True if the topic's MCAP publish_times are a wall clock (not copies of log_time)."""
    for k, m in enumerate(bag.raw_messages(topic)):
        if not m.publish_time or m.publish_time < 10**17 or m.publish_time == m.log_time:
            return False
        if k >= 20:
            break
    return True


# ---------------------------------------------------------------------------- helpers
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


def intervals(mask: np.ndarray) -> list[tuple[int, int]]:
    """[(first, last)] index ranges of the runs of True in a boolean array."""
    m = np.asarray(mask, dtype=bool)
    if m.size == 0:
        return []
    d = np.diff(np.concatenate([[0], m.astype(np.int8), [0]]))
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1
    return list(zip(starts.tolist(), ends.tolist()))


def _dt(t: np.ndarray) -> float:
    """Median sample period [s], rounded to whole nanoseconds."""
    if len(t) < 2:
        return 0.0
    return round(float(np.median(np.diff(t))) * 1e9) * 1e-9


def _pose(run: RunData) -> Pose | None:
    return run.gt if run.gt is not None else run.est


def _no_pose() -> str:
    return "no pose in the bag: neither /ground_truth/odom nor /odom has messages"


# ---------------------------------------------------------------------------- metrics
def metric_distance(run: RunData) -> tuple[Any, str]:
    """Horizontal path length and net displacement."""
    p = _pose(run)
    if p is None:
        return None, _no_pose()
    xy = p.pos[:, :2]
    steps = np.linalg.norm(np.diff(xy, axis=0), axis=1) if len(xy) > 1 else np.zeros(0)
    return {"source": p.topic, "path_length_m": float(steps.sum()),
            "net_displacement_m": float(np.linalg.norm(xy[-1] - xy[0])),
            "duration_s": float(p.t[-1] - p.t[0])}, ""


def _reference(run: RunData) -> Step | None:
    for key in ("/cmd_vel", "/gait_state.cmd_vel"):
        if key in run.refs:
            return run.refs[key]
    return None


def metric_segments(run: RunData, window: float = 5.0) -> tuple[Any, str]:
    """Mean speed per segment of constant command and gait (else fixed windows)."""
    p = _pose(run)
    if p is None:
        return None, _no_pose()
    t = p.t
    vel = p.velocity_yaw_frame()
    ref = _reference(run)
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
    p = _pose(run)
    if p is None:
        return None, _no_pose()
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
    p = _pose(run)
    if p is None:
        return None, _no_pose()
    rpy = p.rpy
    return {"source": p.topic, "roll_deg": stats(rpy[:, 0], 180 / math.pi),
            "pitch_deg": stats(rpy[:, 1], 180 / math.pi), "height_m": stats(p.pos[:, 2])}, ""


def metric_falls(run: RunData, height: float = FALL_HEIGHT,
                 angle_deg: float = FALL_ANGLE_DEG) -> tuple[Any, str]:
    """Intervals in which the torso is below `height` or tilted beyond `angle_deg`."""
    p = _pose(run)
    if p is None:
        return None, _no_pose()
    rpy = np.degrees(p.rpy)
    low = p.pos[:, 2] < height
    tilt = (np.abs(rpy[:, 0]) > angle_deg) | (np.abs(rpy[:, 1]) > angle_deg)
    events = []
    for a, b in intervals(low | tilt):
        reasons = []
        if low[a:b + 1].any():
            reasons.append(f"height < {height:g} m")
        if tilt[a:b + 1].any():
            reasons.append(f"|roll| or |pitch| > {angle_deg:g} deg")
        events.append({"t_start": float(p.t[a]), "t_end": float(p.t[b]),
                       "reason": " and ".join(reasons),
                       "min_height_m": float(p.pos[a:b + 1, 2].min()),
                       "max_abs_roll_deg": float(np.abs(rpy[a:b + 1, 0]).max()),
                       "max_abs_pitch_deg": float(np.abs(rpy[a:b + 1, 1]).max())})
    return {"source": p.topic, "count": len(events), "fell": bool(events), "events": events,
            "criteria": f"torso z < {height:g} m (odom frame) or |roll| or |pitch| > "
                        f"{angle_deg:g} deg"}, ""


def flight_mask(fz: np.ndarray, threshold: float) -> np.ndarray:
    """True where all four normal forces are below `threshold`."""
    return np.all(np.asarray(fz) < threshold, axis=1)


def metric_flight(run: RunData, threshold: float = FLIGHT_THRESHOLD) -> tuple[Any, str]:
    """Flight phases from the foot normal forces."""
    if run.contacts_fz is None or len(run.contacts_fz) == 0:
        return None, "no /foot_contacts in the bag"
    t = run.contacts_t
    dt = _dt(t)
    phases = intervals(flight_mask(run.contacts_fz, threshold))
    dur = np.array([(b - a + 1) * dt for a, b in phases])
    span = float(t[-1] - t[0] + dt) if len(t) else 0.0
    return {"threshold_N": threshold, "count": len(phases),
            "durations_s": dist_stats(dur), "total_s": float(dur.sum()),
            "fraction_of_time": float(dur.sum() / span) if span > 0 else 0.0,
            "phases": [{"t_start": float(t[a]), "duration_s": float((b - a + 1) * dt)}
                       for a, b in phases[:200]],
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


# ---------------------------------------------------------------------------- plots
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
    p = _pose(run)
    if p is None:
        return None, _no_pose()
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
    dt = _dt(t)
    fly = flight_mask(fz, threshold)
    phases = intervals(fly)
    p = _pose(run)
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
        ref = _reference(run)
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
    p = _pose(run)
    if p is None:
        return None, _no_pose()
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
    p = _pose(run)
    if p is None:
        return None, _no_pose()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 7))
    ax.plot(p.pos[:, 0], p.pos[:, 1], lw=1.2, label=f"actual ({p.topic})")
    if run.est is not None and p is not run.est:
        ax.plot(run.est.pos[:, 0], run.est.pos[:, 1], lw=0.8, ls="--", label="estimate (/odom)")
    ref = _reference(run) or run.refs.get("/leg_targets")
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


# ---------------------------------------------------------------------------- entry
def analyze(bag_path: str | Path, out_dir: str | Path | None = None, plots: bool = True,
            flight_threshold: float = FLIGHT_THRESHOLD, segment_window: float = 5.0,
            quiet: bool = False) -> dict[str, Any]:
    """Analyse one bag; write metrics.json (and the plots) to `out_dir`; return the report."""
    bag_path = Path(bag_path)
    out = Path(out_dir) if out_dir else bag_path.with_name(bag_path.name + "_analysis")
    out.mkdir(parents=True, exist_ok=True)
    with open_bag(bag_path, quiet=quiet) as bag:
        run = load_run(bag)
        report: dict[str, Any] = {
            "bag": {"path": str(bag_path), "salvaged": bag.salvaged, "problems": bag.problems,
                    "start_s": bag.start_time * 1e-9, "end_s": bag.end_time * 1e-9,
                    "topics": run.topics}}
        report.update(compute_metrics(run, flight_threshold, segment_window))
        if plots:
            report["plots"], report["plot_null_reasons"] = make_plots(run, out,
                                                                      flight_threshold)
    (out / "metrics.json").write_text(json.dumps(report, indent=2, default=_json_default),
                                      encoding="utf-8")
    report["out_dir"] = str(out)
    return report


def _json_default(o: Any) -> Any:
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def summary(report: dict[str, Any]) -> str:
    """A few lines for the terminal."""
    m = report["metrics"]
    lines = [f"bag {report['bag']['path']}: {sum(report['bag']['topics'].values())} messages, "
             f"{report['bag']['end_s'] - report['bag']['start_s']:.2f} s"]
    if report["bag"]["problems"]:
        lines.append("  problems: " + "; ".join(report["bag"]["problems"]))
    if m["distance"]:
        lines.append(f"  distance {m['distance']['path_length_m']:.3f} m")
    if m["falls"]:
        lines.append(f"  falls {m['falls']['count']}")
    if m["flight_phases"]:
        lines.append(f"  flight phases {m['flight_phases']['count']}")
    if m["estimator_error"]:
        lines.append("  estimator horizontal error at the end "
                     f"{m['estimator_error']['horizontal_error_final_m']:.4f} m")
    if m["qp_solve_time"] and m["qp_solve_time"]["solve_time_us"]:
        lines.append(f"  QP solve median {m['qp_solve_time']['solve_time_us']['median']:.1f} us")
    lat = m["control_loop_latency"]
    if lat and lat.get("joint_states_to_joint_commands_ms"):
        lines.append("  sensor->command median "
                     f"{lat['joint_states_to_joint_commands_ms']['median']:.3f} ms, "
                     f"real-time factor {lat.get('real_time_factor', float('nan')):.2f}")
    for name, why in report["null_reasons"].items():
        lines.append(f"  {name}: null ({why})")
    lines.append(f"  written to {report['out_dir']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """CLI: `python -m scalf_tools.analyze BAG [--out DIR]`."""
    ap = argparse.ArgumentParser(prog="analyze", description=__doc__.split("\n")[0])
    ap.add_argument("bag", help="bag directory (or .mcap file)")
    ap.add_argument("--out", help="output directory (default: <bag>_analysis)")
    ap.add_argument("--no-plots", action="store_true", help="metrics only")
    ap.add_argument("--flight-threshold", type=float, default=FLIGHT_THRESHOLD,
                    help=f"normal force below which a foot is unloaded [N] "
                         f"(default {FLIGHT_THRESHOLD:g})")
    ap.add_argument("--segment", type=float, default=5.0,
                    help="window length when the bag has no command [s] (default 5)")
    args = ap.parse_args(argv)
    try:
        report = analyze(args.bag, args.out, not args.no_plots, args.flight_threshold,
                         args.segment)
    except (BagError, OSError) as exc:
        print(f"analyze: {exc}", file=sys.stderr)
        sys.exit(2)
    print(summary(report))


if __name__ == "__main__":
    main()
