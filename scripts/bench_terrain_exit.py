"""In-process harness: the terrain condition (§2.3.4) on the way to a ramp, in AUTO.

    scripts/bench_terrain_exit.py                      # 30 deg ramp at x = 25 m, 3.2 m/s
    scripts/bench_terrain_exit.py --deg 20 --run-in 20 --speed 2.5
    scripts/bench_terrain_exit.py --slow-exit          # terrain_exit_immediate off
    scripts/bench_terrain_exit.py --flat-exit-at 10    # flat world; the range reads 1.2 m
                                                       # (a slope ahead) for 0.3 s from 10 s
    scripts/bench_terrain_exit.py --world rough --speed 2.5 --seconds 15   # no ramp

Prints when the terrain inclination passes psi_limp and how far the ramp then is ahead of
the front hips, when flying trot ends, when a front foot first touches the ramp (and in
which gait), the slope ahead over x, the largest slope ahead and terrain pitch in flying
trot before the trip, the lowest torso and any fall. With --flat-exit-at it prints how the
trot behaves after the immediate switch at speed. At most 15 s of sim.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time

import numpy as np

from scalf_gait_fsm.gait_config import load_gait_fsm_config
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_types import Gait
from scalf_tools.evaluation.criteria import FALL_HEIGHT
from scalf_tools.inprocess import InProcessHarness


def main() -> int:
    """Run one approach and print the terrain condition's timeline."""
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--world", choices=("slope", "flat", "rough"), default="slope")
    ap.add_argument("--deg", type=float, default=30.0, help="ramp inclination [deg]")
    ap.add_argument("--run-in", type=float, default=25.0, help="ramp start x [m]")
    ap.add_argument("--speed", type=float, default=3.2, help="AUTO command [m/s]")
    ap.add_argument("--seconds", type=float, default=13.0, help="sim time, <= 15 [s]")
    ap.add_argument("--slow-exit", action="store_true",
                    help="terrain_exit_immediate false: slow down first (Fig. 6)")
    ap.add_argument("--flat-exit-at", type=float, default=None, metavar="T",
                    help="flat world; a 1.2 m range reading for 0.3 s from T [s]")
    a = ap.parse_args()
    if not 0.0 < a.seconds <= 15.0:
        ap.error("--seconds must be in (0, 15]")
    ramp = a.world == "slope" and a.flat_exit_at is None
    if ramp:
        h = InProcessHarness(world="slope", world_params={  # friction: the sim node's
            "slope_deg": a.deg, "run_in": a.run_in, "friction": 0.8})
    elif a.world == "rough":  # the rough scenarios' ground
        h = InProcessHarness(world="rough", world_params={"seed": 7, "amplitude": 0.04})
    else:
        h = InProcessHarness(world="flat")
    if a.flat_exit_at is not None:
        real, t_fake = h.sim.terrain_range, a.flat_exit_at
        h.sim.terrain_range = (lambda: 1.2 if t_fake <= h.tick_index * h.dt < t_fake + 0.3
                               else real())
    cfg = dataclasses.replace(load_gait_fsm_config(), terrain_exit_immediate=not a.slow_exit)
    h.fsm = GaitFsm(cfg)
    hip_x = float(h.robot.hip_positions[0][0])
    h.request, h.cmd_vel = "auto", (a.speed, 0.0, 0.0)
    rows = []
    trip = ft_end = on_ramp = fell = None
    ft_max = [0.0, 0.0]  # largest |slope ahead|, |terrain pitch| in flying trot before a trip
    t0 = time.perf_counter()
    for _ in range(int(round(a.seconds / h.dt))):
        lg = h.tick()
        g, tr = lg.extra["gait"], lg.extra["terrain"]
        if g is None:
            continue
        x, gait = float(lg.gt_position[0]), Gait(g.gait)
        rows.append((lg.t, x, float(lg.gt_position[2]), float(lg.gt_vel_world[0]), gait,
                     tr.ahead if tr.ahead is not None else math.nan))
        if trip is None and gait == Gait.FLYING_TROT:
            ft_max = [max(ft_max[0], abs(tr.ahead or 0.0)), max(ft_max[1], tr.feet or 0.0)]
        if trip is None and tr.inclination is not None and tr.inclination > cfg.psi_limp:
            trip = (lg.t, x, gait)
        if trip is not None and ft_end is None and gait != Gait.FLYING_TROT:
            ft_end = (lg.t, g.transition_reason)
        feet = h.sim.foot_positions()
        if ramp and on_ramp is None and any(
                lg.contact[i] and feet[i][0] >= a.run_in for i in (0, 1)):
            on_ramp = (lg.t, gait)
        if lg.gt_position[2] < FALL_HEIGHT:
            fell = (lg.t, x)
            break
    wall = time.perf_counter() - t0
    print(f"{a.seconds:g} s sim in {wall:.1f} s wall; invalid readings {h.terrain_ahead.counts}")
    changes = [(r[0], r[1], p[4].name, r[4].name) for p, r in zip(rows, rows[1:])
               if p[4] != r[4]]
    for t, x, g0, g1 in changes:
        print(f"  {t:7.3f} s  x {x:6.2f} m: {g0} -> {g1}")
    if trip is not None:
        where = (f": ramp {a.run_in - trip[1] - hip_x:.3f} m ahead of the front hips"
                 if ramp else "")
        print(f"inclination > psi_limp at {trip[0]:.3f} s in {trip[2].name}, x {trip[1]:.2f}"
              f" m{where}")
    if ft_end is not None:
        print(f"flying trot ended at {ft_end[0]:.3f} s "
              f"({ft_end[0] - trip[0]:.3f} s after): {ft_end[1]}")
    if on_ramp is not None:
        print(f"first front-foot contact on the ramp at {on_ramp[0]:.3f} s, in "
              f"{on_ramp[1].name}")
    if a.flat_exit_at is not None:
        w = [r for r in rows if a.flat_exit_at <= r[0] <= a.flat_exit_at + 3.0]
        v = np.array([r[3] for r in w])
        print(f"{a.flat_exit_at:g}-{a.flat_exit_at + 3:g} s: lowest torso "
              f"{min(r[2] for r in w):.3f} m, vx {v.min():.2f}..{v.max():.2f} m/s")
    if ramp:
        print("torso x [m]: slope ahead [deg] (every 0.25 m from 3 m before the ramp)")
        for m in np.arange(a.run_in - 3.0, a.run_in + 0.5, 0.25):
            r = next((r for r in rows if r[1] >= m), None)
            if r is not None:
                print(f"  {r[1]:6.2f}: {math.degrees(r[5]):6.2f} ({r[4].name})")
    print(f"in flying trot before any trip: |slope ahead| <= {ft_max[0]:.4f} rad, |terrain "
          f"pitch| <= {ft_max[1]:.4f} rad")
    print(f"lowest torso {min(r[2] for r in rows):.3f} m"
          + (f"; FELL at {fell[0]:.2f} s, x {fell[1]:.2f} m" if fell else ""))
    return 0


if __name__ == "__main__":
    sys.exit(main())
