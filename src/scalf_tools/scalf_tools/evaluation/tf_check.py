"""Check a bag's /tf against the robot: `python -m scalf_tools.evaluation.tf_check BAG`.

The state publisher publishes /tf at its `publish_frequency` (50 Hz: one tick in ten at
500 Hz). For every tick with an estimate (an /odom stamp; the sim re-sends tick 0, repeated
stamps count once) that has an odom -> base_link transform on /tf, the chain odom ->
base_link -> every foot must resolve from that tick's /tf transforms (looked up by exact
`header.stamp`, no interpolation) and /tf_static. Then odom -> base_link must equal /odom's
pose, and base_link -> foot the leg kinematics (`scalf_description.kinematics`, from
robot.yaml, not from the URDF) of that tick's /joint_states, both to `tol` (1e-6 m;
rotations to 1e-6 as a quaternion distance). And /tf must cover the estimate: from the
first /odom stamp to the last, no stretch longer than `max_gap` (0.1 s of sim time) has
no checked tick.

No rclpy: the bag is read with `scalf_tools.bag.open_bag`. Exit status: 0 every tick passes,
1 a tick fails (the first few are listed), 2 a bag that cannot be checked (no /tf, no /odom).
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from scalf_description.kinematics import LegKinematics
from scalf_description.params import LEG_NAMES, joint_order, load_robot_params
from scalf_tools.bag import BagError, open_bag

Transform = tuple[np.ndarray, np.ndarray]  # translation (3,) [m], quaternion (x, y, z, w)


def _stamp(header: Any) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (x, y, z, w) quaternions."""
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return np.array([aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw,
                     aw * bw - ax * bx - ay * by - az * bz])


def _rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """v rotated by the unit quaternion q (x, y, z, w): v + w t + u x t, t = 2 u x v, in
    floats (np.cross is slow on 3-vectors: docs/architecture.md, "tf_check")."""
    ux, uy, uz, w = (float(c) for c in q)
    vx, vy, vz = (float(c) for c in v)
    tx, ty, tz = 2.0 * (uy * vz - uz * vy), 2.0 * (uz * vx - ux * vz), 2.0 * (ux * vy - uy * vx)
    return np.array([vx + w * tx + (uy * tz - uz * ty), vy + w * ty + (uz * tx - ux * tz),
                     vz + w * tz + (ux * ty - uy * tx)])


def compose(a: Transform, b: Transform) -> Transform:
    """a * b: b expressed in a's parent frame."""
    return a[0] + _rotate(a[1], b[0]), _quat_mul(a[1], b[1])


def quat_distance(a: np.ndarray, b: np.ndarray) -> float:
    """1 - |<a, b>| of unit quaternions (0 for the same rotation, either sign)."""
    return float(1.0 - abs(float(np.dot(a, b))))


@dataclass
class TfTree:
    """Transforms by child frame: the static ones, and the dynamic ones by exact stamp."""

    static: dict[str, tuple[str, Transform]] = field(default_factory=dict)
    dynamic: dict[str, dict[int, tuple[str, Transform]]] = field(default_factory=dict)

    def add(self, msg: Any, static: bool) -> None:
        """Add every transform of a tf2_msgs/TFMessage."""
        for ts in msg.transforms:
            tr, rot = ts.transform.translation, ts.transform.rotation
            item = (ts.header.frame_id, (np.array([tr.x, tr.y, tr.z]),
                                         np.array([rot.x, rot.y, rot.z, rot.w])))
            if static:
                self.static[ts.child_frame_id] = item
            else:
                self.dynamic.setdefault(ts.child_frame_id, {})[_stamp(ts.header)] = item

    def lookup(self, target: str, source: str, stamp: int) -> Transform:
        """The pose of `source` in `target` at `stamp`; KeyError names the missing link."""
        chain: list[Transform] = []
        frame = source
        for _ in range(64):
            if frame == target:
                out: Transform = (np.zeros(3), np.array([0.0, 0.0, 0.0, 1.0]))
                for t in reversed(chain):
                    out = compose(out, t)
                return out
            if frame in self.static:
                parent, t = self.static[frame]
            elif stamp in self.dynamic.get(frame, {}):
                parent, t = self.dynamic[frame][stamp]
            else:
                raise KeyError(f"no transform to {frame!r} at {stamp * 1e-9:.3f} s")
            chain.append(t)
            frame = parent
        raise KeyError(f"no chain from {source!r} to {target!r} (a loop?)")


@dataclass
class TfReport:
    """The outcome of a check."""

    ticks: int = 0           # ticks with an estimate and odom -> base_link on /tf: checked
    estimate_ticks: int = 0  # ticks with an estimate (/odom stamps)
    max_gap_s: float = 0.0   # longest stretch of the estimate without a checked tick [s]
    unresolved: int = 0
    max_odom_error_m: float = 0.0
    max_odom_rot_error: float = 0.0
    max_foot_error_m: float = 0.0
    no_joint_state: int = 0
    failing_ticks: int = 0
    failures: list[str] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return self.ticks > 0 and not self.failures

    def summary(self) -> str:
        return (f"{self.ticks} of {self.estimate_ticks} ticks with an estimate have /tf "
                f"(longest gap {self.max_gap_s:.3f} s): {self.failing_ticks} failed, "
                f"{self.unresolved} unresolved, "
                f"{self.no_joint_state} without /joint_states; odom -> base_link vs /odom "
                f"max {self.max_odom_error_m:.3g} m (rotation {self.max_odom_rot_error:.3g}); "
                f"base_link -> foot vs the leg kinematics max {self.max_foot_error_m:.3g} m")


def check_bag(path: str | Path, tol: float = 1e-6, robot_yaml: str | None = None,
              feet: tuple[str, ...] = tuple(f"{leg}_foot" for leg in LEG_NAMES),
              odom_frame: str = "odom", base_frame: str = "base_link",
              max_gap: float = 0.1) -> TfReport:
    """Check the /tf of the bag at `path` (see the module docstring). Raises BagError."""
    kin = LegKinematics(load_robot_params(robot_yaml))
    bag = open_bag(path, quiet=True)
    try:
        for topic in ("/tf", "/odom", "/joint_states"):
            if topic not in bag.topics:
                raise BagError(f"{path}: the bag has no {topic}")
        tree = TfTree()
        odom: dict[int, Transform] = {}
        joints: dict[int, np.ndarray] = {}
        for m in bag.messages(["/tf", "/tf_static", "/odom", "/joint_states"]):
            msg = bag.deserialize(m)
            if m.topic in ("/tf", "/tf_static"):
                tree.add(msg, m.topic == "/tf_static")
            elif m.topic == "/odom":
                p, o = msg.pose.pose.position, msg.pose.pose.orientation
                odom[_stamp(msg.header)] = (np.array([p.x, p.y, p.z]),
                                            np.array([o.x, o.y, o.z, o.w]))
            else:
                idx = joint_order(list(msg.name))
                joints[_stamp(msg.header)] = np.asarray(msg.position, dtype=float)[idx]
    finally:
        bag.close()
    if not odom:
        raise BagError(f"{path}: the bag has no /odom message")
    rep = TfReport(estimate_ticks=len(odom))
    stamps = sorted(odom)
    with_tf = [ns for ns in stamps if ns in tree.dynamic.get(base_frame, {})]
    edges = [stamps[0]] + with_tf + [stamps[-1]]
    gaps = [(b - a, a, b) for a, b in zip(edges, edges[1:])]
    gap, gap_from, gap_to = max(gaps)
    rep.max_gap_s = gap * 1e-9
    if rep.max_gap_s > max_gap:
        rep.failures.append(f"no /tf of {odom_frame} -> {base_frame} from t = "
                            f"{gap_from * 1e-9:.3f} s to {gap_to * 1e-9:.3f} s "
                            f"({rep.max_gap_s:.3f} s > max_gap {max_gap:g} s)")
    for stamp in with_tf:
        rep.ticks += 1
        fails: list[str] = []
        try:
            base = tree.lookup(odom_frame, base_frame, stamp)
            err = float(np.linalg.norm(base[0] - odom[stamp][0]))
            rot = quat_distance(base[1], odom[stamp][1])
            rep.max_odom_error_m = max(rep.max_odom_error_m, err)
            rep.max_odom_rot_error = max(rep.max_odom_rot_error, rot)
            if err > tol or rot > tol:
                fails.append(f"odom -> {base_frame} differs from /odom by {err:.3g} m, "
                             f"rotation {rot:.3g}")
            q = joints.get(stamp)
            if q is None:
                rep.no_joint_state += 1
                fails.append("no /joint_states of this tick")
            feet_kin = kin.foot_in_body_all(q) if q is not None else None
            for i, foot in enumerate(feet):
                ft = tree.lookup(base_frame, foot, stamp)
                tree.lookup(odom_frame, foot, stamp)
                if feet_kin is not None:
                    e = float(np.linalg.norm(ft[0] - feet_kin[i]))
                    rep.max_foot_error_m = max(rep.max_foot_error_m, e)
                    if e > tol:
                        fails.append(f"{base_frame} -> {foot} differs from the leg "
                                     f"kinematics by {e:.3g} m")
        except KeyError as exc:
            rep.unresolved += 1
            fails.append(str(exc.args[0]))
        if fails:
            rep.failing_ticks += 1
            if len(rep.failures) < 10:  # the first ten are listed, every one is counted
                rep.failures.append(f"t = {stamp * 1e-9:.3f} s: " + "; ".join(fails))
    return rep


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scalf_tools.evaluation.tf_check",
                                 description=__doc__.split("\n\n")[0])
    ap.add_argument("bag", help="bag directory or .mcap file")
    ap.add_argument("--tol", type=float, default=1e-6, help="position tolerance [m]")
    ap.add_argument("--robot", default=None, help="robot.yaml (default: the installed one)")
    ap.add_argument("--max-gap", type=float, default=0.1,
                    help="longest stretch of the estimate without /tf [s, sim]")
    args = ap.parse_args(argv)
    try:
        rep = check_bag(args.bag, args.tol, args.robot, max_gap=args.max_gap)
    except (BagError, ValueError) as exc:
        print(f"tf_check: {exc}", file=sys.stderr)
        return 2
    print(rep.summary())
    for line in rep.failures:
        print(f"  FAIL {line}")
    print("tf_check: PASSED" if rep.passed else "tf_check: FAILED")
    return 0 if rep.passed else 1


if __name__ == "__main__":
    sys.exit(main())
