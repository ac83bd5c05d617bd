"""In-process harness runs: speed reached per command and the harness's real-time factor.

    scripts/bench_inprocess.py trot 2.6            # trot at 1.5 Hz, command 2.6 m/s
    scripts/bench_inprocess.py flying_trot 4.0     # via trot 1 m/s, then flying trot

Prints the mean ground-truth forward speed over the last 5 s, the lowest torso height, the
gait at the end and the wall-clock real-time factor of the harness (same cores and data
flow as the ROS graph, no DDS).
"""

from __future__ import annotations

import sys
import time

import numpy as np

from scalf_tools.evaluation.criteria import FALL_HEIGHT
from scalf_tools.inprocess import InProcessHarness


def main() -> int:
    """Run one gait at one command."""
    gait = sys.argv[1] if len(sys.argv) > 1 else "trot"
    vx = float(sys.argv[2]) if len(sys.argv) > 2 else 1.0
    seconds = float(sys.argv[3]) if len(sys.argv) > 3 else 10.0
    h = InProcessHarness(spawn="stand")
    t0 = time.perf_counter()
    h.run(1.0)
    h.request = "trot"
    if gait == "flying_trot":
        h.cmd_vel = (1.0, 0.0, 0.0)
        h.run(3.0)
        h.request = "flying_trot"
        h.run(1.0)
    h.cmd_vel = (vx, 0.0, 0.0)
    logs = h.run(seconds)
    wall = time.perf_counter() - t0
    sim = logs[-1].t + h.dt
    v = np.array([lg.gt_vel_world[0] for lg in logs[-int(5.0 / h.dt):]])
    z = min(lg.gt_position[2] for lg in logs)
    g = logs[-1].extra["gait"]
    print(f"{gait} command {vx:.2f} m/s: mean vx last 5 s {v.mean():.3f} m/s, lowest torso "
          f"{z:.3f} m ({'FELL' if z < FALL_HEIGHT else 'no fall'}), gait at end {int(g.gait)}, "
          f"harness real-time factor {sim / wall:.2f}")
    return 0 if z >= FALL_HEIGHT else 1


if __name__ == "__main__":
    sys.exit(main())
