"""Estimator accuracy against ground truth in the in-process harness (issue 17).

    scripts/bench_estimator.py [--profile realistic] [--seed 0] [--gait trot] [--vx 2.0]
        [--seconds 30] [--set estimator.NAME=VALUE ...]

Stands 1 s, trots at 1 m/s until 3 s, then runs the gait at --vx on flat ground for
--seconds, and prints, over the time from 5 s (ground truth, /odom = the estimator's
output): the horizontal velocity RMS error [m/s], the roll and pitch RMS errors [deg], the
largest |z error| [m] and the horizontal position drift as a share of the distance run.
"""

from __future__ import annotations

import argparse
import math
import sys

import numpy as np

from scalf_estimator.estimator_config import load_estimator_config
from scalf_tools.inprocess import InProcessHarness


def _rp(q: np.ndarray) -> tuple[float, float]:
    """Roll and pitch [rad] of a (w, x, y, z) quaternion."""
    w, x, y, z = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return roll, pitch


def parse_args(argv: list[str] | None, doc: str | None, profile: str = "realistic",
               seconds: float = 30.0) -> argparse.Namespace:
    """The run's options (shared with scripts/diag_estimator_height.py)."""
    ap = argparse.ArgumentParser(description=doc,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--profile", choices=("ideal", "realistic"), default=profile)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--gait", choices=("trot", "flying_trot"), default="trot")
    ap.add_argument("--vx", type=float, default=2.0)
    ap.add_argument("--seconds", type=float, default=seconds)
    ap.add_argument("--set", action="append", default=[], metavar="estimator.NAME=VALUE")
    return ap.parse_args(argv)


def make_harness(a: argparse.Namespace) -> InProcessHarness:
    """The harness of the options: profile, seed, and the estimator with the --set values."""
    h = InProcessHarness(profile=a.profile, seed=a.seed)
    if a.set:
        import dataclasses
        kw = {}
        for item in a.set:
            k, v = item.split("=", 1)
            name = k.removeprefix("estimator.")
            kw[name] = (v.lower() == "true") if v.lower() in ("true", "false") else float(v)
        from scalf_estimator.estimator_core import EstimatorCore
        h.est = EstimatorCore(h.robot, dataclasses.replace(load_estimator_config(), **kw))
    return h


def drive(h: InProcessHarness, a: argparse.Namespace) -> list:
    """Stand 1 s, trot at 1 m/s until 3 s, then the gait at --vx for --seconds; the logs."""
    logs = h.run(1.0)
    h.request, h.cmd_vel = "trot", (1.0, 0.0, 0.0)
    logs += h.run(2.0)
    h.request, h.cmd_vel = a.gait, (a.vx, 0.0, 0.0)
    logs += h.run(a.seconds)
    return logs


def main(argv: list[str] | None = None) -> int:
    """Run and print one line; exit 1 on a fall."""
    a = parse_args(argv, __doc__)
    logs = drive(make_harness(a), a)
    sel = [lg for lg in logs if lg.t >= 5.0]
    ev = np.array([lg.est_vel_world[:2] - lg.gt_vel_world[:2] for lg in sel])
    rp = np.array([np.subtract(_rp(lg.est_quat), _rp(lg.gt_quat)) for lg in sel])
    ez = np.array([lg.est_position[2] - lg.gt_position[2] for lg in sel])
    gt0, gt1 = sel[0].gt_position, sel[-1].gt_position
    e0 = sel[0].est_position[:2] - gt0[:2]
    e1 = sel[-1].est_position[:2] - gt1[:2]
    dist = float(np.sum(np.linalg.norm(np.diff([lg.gt_position[:2] for lg in sel], axis=0),
                                       axis=1)))
    fell = min(lg.gt_position[2] for lg in logs) < 0.45
    print(f"{a.profile} seed {a.seed} {a.gait} {a.vx} m/s {a.set}: "
          f"v_xy RMS {math.sqrt(np.mean(np.sum(ev ** 2, axis=1))):.3f} m/s, "
          f"roll RMS {math.degrees(math.sqrt(np.mean(rp[:, 0] ** 2))):.2f} deg, "
          f"pitch RMS {math.degrees(math.sqrt(np.mean(rp[:, 1] ** 2))):.2f} deg, "
          f"|z err| max {np.max(np.abs(ez)):.3f} m (end {ez[-1]:+.3f}), "
          f"xy drift {np.linalg.norm(e1 - e0):.3f} m over {dist:.1f} m "
          f"({100 * np.linalg.norm(e1 - e0) / max(dist, 1e-9):.2f} %)"
          + (" FELL" if fell else ""))
    return 1 if fell else 0


if __name__ == "__main__":
    sys.exit(main())
