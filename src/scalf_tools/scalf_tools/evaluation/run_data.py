"""The series of one recorded run, loaded from its bag for the metrics and checks (no rclpy).

Poses: /ground_truth/odom (the truth) and /odom; time is the header stamp (sim time) and
repeated stamps (the sim re-sends tick 0 while it waits) count once. Velocity references
(/cmd_vel, /gait_state.cmd_vel, /leg_targets), the gait, foot contacts, /force_distribution
and, for the latency metric, the MCAP publish_times (DDS source timestamps) by stamp.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from scalf_tools.bag import Bag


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
    fall_detections: list[dict[str, Any]] | None = None     # the FSM's latched falls
    contacts_t: np.ndarray | None = None
    contacts_fz: np.ndarray | None = None                   # (N, 4) [N]
    contacts_flag: np.ndarray | None = None                 # (N, 4) bool
    fd: dict[str, np.ndarray] | None = None
    pub_times: dict[str, dict[int, list[int]]] = field(default_factory=dict)
    wall_publish_times: bool = False


def fall_detections(t: Sequence[float], fallen: Sequence[bool],
                    reasons: Sequence[str]) -> list[dict[str, Any]]:
    """The gait FSM's falls: each rise of /gait_state `fallen`, with its time and reason
    (bags recorded before the field existed have none)."""
    out, before = [], False
    for ti, f, why in zip(t, fallen, reasons):
        if f and not before:
            out.append({"t": float(ti), "reason": why})
        before = f
    return out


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
        run.fall_detections = fall_detections(
            t, [bool(getattr(o, "fallen", False)) for _, o in rows],
            [str(getattr(o, "fall_reason", "")) for _, o in rows])
    if topics.get("/leg_targets"):
        rows = _unique_by_stamp([(_stamp(o), o) for o in
                                 (bag.deserialize(m) for m in bag.messages(["/leg_targets"]))])
        run.refs["/leg_targets"] = Step("/leg_targets", np.array([s for s, _ in rows]) * 1e-9,
                                        np.array([[o.vx, o.vy, o.yaw_rate] for _, o in rows]))
    # The true contact forces where the sim published them (a sensor profile with noisy,
    # delayed force sensing), else the sensor's, which are then the truth.
    fc_topic = ("/ground_truth/foot_contacts" if topics.get("/ground_truth/foot_contacts")
                else "/foot_contacts")
    if topics.get(fc_topic):
        rows = _unique_by_stamp([(_stamp(o), o) for o in (
            bag.deserialize(m) for m in bag.messages([fc_topic]))])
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
        run.pub_times = _publish_times_by_stamp(bag, [t for t in latency_topics
                                                      if topics.get(t)])
    return run


def _publish_times_by_stamp(bag: Bag, topics: list[str]) -> dict[str, dict[int, list[int]]]:
    """Per topic, {header stamp (/clock: its value) [ns]: sorted publish_times [ns]}; one
    pass over the bag for all of them."""
    out: dict[str, dict[int, list[int]]] = {t: {} for t in topics}
    if not topics:
        return out
    for m in bag.raw_messages(topics):
        data = m.data
        if len(data) >= 12 and data[:2] == b"\x00\x01":
            # Little-endian CDR: the header stamp (and Clock.clock) is the first field, right
            # after the 4-byte encapsulation header. Reading it in place is much faster than
            # a full deserialization (docs/recording.md, Analysis).
            sec, nsec = struct.unpack_from("<iI", data, 4)
            stamp = sec * 1_000_000_000 + nsec
        else:
            o = bag.deserialize(m)
            stamp = (int(o.clock.sec) * 1_000_000_000 + int(o.clock.nanosec)
                     if m.topic == "/clock" else _stamp(o))
        out[m.topic].setdefault(stamp, []).append(int(m.publish_time or 0))
    for by_stamp in out.values():
        for v in by_stamp.values():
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



def pose_of(run: RunData) -> Pose | None:
    """The pose series the metrics use: ground truth, else /odom."""
    return run.gt if run.gt is not None else run.est


def no_pose_reason() -> str:
    """Why a pose metric is null."""
    return "no pose in the bag: neither /ground_truth/odom nor /odom has messages"


def command_reference(run: RunData) -> Step | None:
    """The velocity command: /cmd_vel, else the FSM's limited /gait_state.cmd_vel."""
    for key in ("/cmd_vel", "/gait_state.cmd_vel"):
        if key in run.refs:
            return run.refs[key]
    return None
