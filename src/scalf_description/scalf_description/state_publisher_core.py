"""Core of the state publisher (the robot_state_publisher equivalent), pure Python.

From the robot's kinematic tree (scalf_description.urdf): the URDF, the fixed transforms
(/tf_static: feet, imu_link, range_link), and per input message the transforms of /tf: the
12 revolute joints for a joint state, odom -> base_link for the estimator's /odom pose, and
odom -> ground_truth_frame for the sim's /ground_truth/odom (evaluation only). Nothing here
feeds a controller. Quaternions are (w, x, y, z).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from scalf_description.config_loader import config_from_mapping, params_section, read_params_file
from scalf_description.params import JOINT_NAMES, RobotParams, joint_order, package_config
from scalf_description.urdf import FrameTransform, robot_tree, urdf_xml

_PACKAGE = "scalf_description"


@dataclass(frozen=True)
class StatePublisherConfig:
    """Frame ids and the /tf rate (config/state_publisher.yaml has the same names and
    defaults)."""

    odom_frame: str = "odom"                            # world frame (REP-105)
    base_frame: str = "base_link"                       # torso, the URDF's root link
    ground_truth_frame: str = "ground_truth/base_link"  # "" = no ground truth frame
    publish_frequency: float = 50.0  # most /tf per stream [Hz, by stamp]; 0 = every input

    def __post_init__(self) -> None:
        freq = self.publish_frequency
        if isinstance(freq, bool) or not isinstance(freq, (int, float)) \
                or not math.isfinite(freq) or freq < 0.0:
            raise ValueError(f"publish_frequency must be a finite number >= 0 [Hz], got "
                             f"{freq!r}")
        names = [f.name for f in fields(self) if f.name != "publish_frequency"]
        for name in names:
            if not isinstance(getattr(self, name), str):
                raise ValueError(f"{name} must be a string, got {getattr(self, name)!r}")
        for name in ("odom_frame", "base_frame"):
            if not getattr(self, name):
                raise ValueError(f"{name} must not be empty")
        frames = {n: getattr(self, n) for n in names}
        used = [f for f in frames.values() if f]
        if len(set(used)) != len(used):
            raise ValueError(f"frame ids must differ, got {frames}")

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any]) -> StatePublisherConfig:
        """From a flat mapping or a parameter file mapping (/**: ros__parameters:);
        unknown keys raise ValueError."""
        return config_from_mapping(cls, params_section(m), to_float=False)


def default_config_path() -> Path:
    """share/scalf_description/config/state_publisher.yaml if installed, else the source's."""
    return package_config(_PACKAGE, "state_publisher.yaml", __file__)


def load_state_publisher_config(path: str | Path | None = None) -> StatePublisherConfig:
    """Read a state_publisher.yaml (/**: ros__parameters:) into a StatePublisherConfig."""
    return StatePublisherConfig.from_mapping(read_params_file(path, default_config_path)[1])


class BadInput(ValueError):
    """An input message the core skips; `kind` tells the problems apart (one warning each):
    'joint_names', 'joint_values', 'pose'."""

    def __init__(self, kind: str, message: str) -> None:
        super().__init__(message)
        self.kind = kind


def frame_mismatch(topic: str, frame_id: str, child_frame_id: str, want_frame: str,
                   want_child: str | None = None) -> str | None:
    """A one-line warning if a pose message's frame ids are not the configured ones (its
    transform is published with the configured ids), else None. want_child None: the child
    is not checked."""
    if frame_id == want_frame and want_child in (None, child_frame_id):
        return None
    want = repr(want_frame) if want_child is None else f"{want_frame!r} -> {want_child!r}"
    return (f"{topic}: frame ids {frame_id!r} -> {child_frame_id!r}, expected {want}; "
            "publishing with the configured ids (reported once)")


class StatePublisherCore:
    """The transforms of one robot. Per stream (joints, odom, ground truth) an input is
    published when `due`: with publish_frequency f > 0, once per 1 / f window of the stamp's
    time axis, at the window's tick (the first stamp any stream published in it), so the
    streams of one tick are published together and /tf resolves the whole tree at that
    stamp (a stream that starts mid-window waits for the next window); with f = 0 every
    input. A repeated stamp (a re-sent tick) is never due, so /tf never carries the same
    frame at the same time twice; a stamp earlier than the stream's last (a restarted sim)
    is due and starts the windows again."""

    def __init__(self, robot: RobotParams, cfg: StatePublisherConfig | None = None) -> None:
        self.cfg = cfg if cfg is not None else StatePublisherConfig()
        self.tree = robot_tree(robot, base_link=self.cfg.base_frame)
        self.urdf = urdf_xml(self.tree)
        self._names: list[str] | None = None
        self._idx = np.arange(len(JOINT_NAMES))
        self._last: dict[str, int] = {}        # stream -> its last published stamp
        self._window_tick: dict[int, int] = {}  # window index -> the stamp published in it
        f = self.cfg.publish_frequency
        self._period_ns = int(round(1e9 / f)) if f > 0.0 else 0

    def due(self, stream: str, stamp_ns: int) -> bool:
        """True if an input of `stream` ('joints', 'odom', 'ground_truth') stamped
        `stamp_ns` would be published (nothing is recorded: a node can ask before it
        deserializes the message)."""
        last = self._last.get(stream)
        if last is not None and stamp_ns < last:
            return True
        if stamp_ns == last:
            return False
        if self._period_ns == 0:
            return True
        window = stamp_ns // self._period_ns
        if last is not None and window == last // self._period_ns:
            return False
        return self._window_tick.get(window, stamp_ns) == stamp_ns

    def static_transforms(self) -> list[FrameTransform]:
        """The fixed joints' transforms, for /tf_static."""
        return self.tree.fixed_transforms()

    def _skip(self, stream: str, stamp_ns: int) -> bool:
        """Not due (see `due`); a due stamp is recorded as the stream's last published."""
        if not self.due(stream, stamp_ns):
            return True
        last = self._last.get(stream)
        if last is not None and stamp_ns < last:
            self._window_tick.clear()
        self._last[stream] = stamp_ns
        if self._period_ns:
            window = stamp_ns // self._period_ns
            self._window_tick.setdefault(window, stamp_ns)
            for old in [w for w in self._window_tick if w < window - 8]:
                del self._window_tick[old]
        return False

    def joint_tick(self, stamp_ns: int, names: Sequence[str],
                   positions: Sequence[float]) -> list[FrameTransform] | None:
        """Transforms of the 12 revolute joints from a joint state (names and positions in the
        message's order); None when not `due`. BadInput if a joint is missing, the
        arrays differ in length or a position is not finite."""
        names = list(names)
        if len(positions) != len(names):
            raise BadInput("joint_names", f"joint state has {len(names)} names but "
                           f"{len(positions)} positions")
        if names != self._names:
            try:
                self._idx = joint_order(names)
            except ValueError as exc:
                raise BadInput("joint_names", f"joint state: {exc}") from None
            self._names = names
        q = np.asarray(positions, dtype=float)[self._idx]
        if not np.all(np.isfinite(q)):
            bad = [JOINT_NAMES[k] for k in np.flatnonzero(~np.isfinite(q))]
            raise BadInput("joint_values", f"joint state: non-finite positions of {bad}")
        if self._skip("joints", stamp_ns):
            return None
        return self.tree.joint_transforms(q)

    def _pose(self, stream: str, child: str, stamp_ns: int, position: Sequence[float],
              quat_wxyz: Sequence[float]) -> list[FrameTransform] | None:
        p = tuple(float(v) for v in position)
        q = tuple(float(v) for v in quat_wxyz)
        if len(p) != 3 or len(q) != 4 or not all(math.isfinite(v) for v in p + q) \
                or sum(v * v for v in q) == 0.0:
            raise BadInput("pose", f"{stream} pose is not finite: position {list(p)}, "
                           f"quaternion {list(q)}")
        if self._skip(stream, stamp_ns):
            return None
        return [FrameTransform(self.cfg.odom_frame, child, (p[0], p[1], p[2]),
                               (q[0], q[1], q[2], q[3]))]

    def odom_tick(self, stamp_ns: int, position: Sequence[float],
                  quat_wxyz: Sequence[float]) -> list[FrameTransform] | None:
        """odom -> base_link at the estimated torso pose; None when not `due`."""
        return self._pose("odom", self.cfg.base_frame, stamp_ns, position, quat_wxyz)

    def ground_truth_tick(self, stamp_ns: int, position: Sequence[float],
                          quat_wxyz: Sequence[float]) -> list[FrameTransform] | None:
        """odom -> ground_truth_frame at the true torso pose (evaluation only); None when not
        `due` or with no ground_truth_frame."""
        if not self.cfg.ground_truth_frame:
            return None
        return self._pose("ground_truth", self.cfg.ground_truth_frame, stamp_ns, position,
                          quat_wxyz)
