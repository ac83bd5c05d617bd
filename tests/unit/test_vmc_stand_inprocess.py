"""The stance VMC's stand in the in-process harness (sim + estimator + VMC, no gait nodes, as
tests/integration/test_vmc_stand.py starts them over ROS, where the identity test ties the
two bit for bit): it stands up from the crouched spawn, holds the stand, recovers from a
lateral push and tracks height commands. The assertions are those it had over ROS (issue 5).
"""

from __future__ import annotations

import numpy as np
from scipy.spatial.transform import Rotation

from scalf_description.kinematics import LegKinematics
from scalf_description.params import load_robot_params
from scalf_tools.inprocess import InProcessHarness
from scalf_vmc.interfaces import TorsoTargets

ROBOT = load_robot_params()
KIN = LegKinematics(ROBOT)


def _feet_world(h: InProcessHarness) -> np.ndarray:
    """The four feet in the world at the coming tick (ground truth, for evaluation)."""
    gt, js = h.sim.ground_truth(), h.sim.joint_state()
    r = Rotation.from_quat(np.r_[gt.quat[1:], gt.quat[0]])
    return r.apply(KIN.foot_in_body_all(np.asarray(js.q))) + np.asarray(gt.position)


def test_stand_hold_push_and_height() -> None:
    """Stand 10 s (< 1 cm, < 0.5 deg); 800 N push recovered in 2 s; +-5 cm height tracked."""
    h = InProcessHarness(spawn="crouch")
    # the test plays the planner, as over ROS: a height target (the stand height first)
    h.torso_targets = TorsoTargets(height=ROBOT.stand_height)
    logs = [h.tick() for _ in range(int(12.0 * 500) + 1)]
    hold = [g for g in logs if 2.0 - 1e-9 <= g.t <= 12.0 + 1e-9]
    z = np.array([g.gt_position[2] for g in hold])
    rp = np.degrees(np.abs(Rotation.from_quat(
        [np.r_[g.gt_quat[1:], g.gt_quat[0]] for g in hold]).as_euler("xyz")[:, :2]))
    print(f"stand 2-12 s: height error max {1000 * np.abs(z - 0.81).max():.2f} mm, "
          f"roll/pitch max {rp.max():.4f} deg")
    assert np.abs(z - ROBOT.stand_height).max() < 0.01
    assert rp.max() < 0.5

    h.push(12.5, np.array([0.0, 800.0, 0.0]), 0.2)
    while h.tick_index * h.period_ns < 12_500_000_000:
        logs.append(h.tick())
    feet0 = _feet_world(h)
    after = []
    while h.tick_index * h.period_ns <= 15_000_000_000:
        feet1 = _feet_world(h)
        after.append(h.tick())
    logs += after
    roll = np.degrees(Rotation.from_quat(
        [np.r_[g.gt_quat[1:], g.gt_quat[0]] for g in after]).as_euler("xyz")[:, 0])
    t_after = np.array([g.t for g in after])
    late = np.abs(roll[t_after >= 14.5])
    vy_before = max(abs(g.gt_vel_world[1]) for g in logs[:-len(after)] if g.t >= 2.0)
    vy = max(abs(g.gt_vel_world[1]) for g in after)
    print(f"push 800 N: peak roll {np.abs(roll).max():.3f} deg, max |roll| 2 s after "
          f"{late.max():.4f} deg; peak |vy| {vy:.3f} m/s (before it {vy_before:.4f} m/s)")
    assert vy > 0.05 > vy_before, "the stimulus: the push moved the torso sideways"
    assert late.max() < 0.5
    assert all(g.contact.all() for g in after), "a foot left the ground"
    slip = np.linalg.norm((feet1 - feet0)[:, :2], axis=1)
    print(f"foot slip during the push: {np.round(100 * slip, 2)} cm")
    assert slip.max() <= 0.02

    for h_cmd in (ROBOT.stand_height + 0.05, ROBOT.stand_height - 0.05):
        h.torso_targets = TorsoTargets(height=h_cmd)
        t0 = logs[-1].t
        while logs[-1].t < t0 + 2.0 - 1e-9:
            logs.append(h.tick())
        z_now = float(h.sim.ground_truth().position[2])
        print(f"height command {h_cmd:.3f} m: reached {z_now:.4f} m")
        assert abs(z_now - h_cmd) < 0.01
    solve = np.array([g.solve_time_us for g in logs if g.qp_status == "solved"])
    fallbacks = sum(1 for g in logs if g.qp_status.startswith("fallback"))
    print(f"QP solve time over {len(solve)} ticks: median {np.median(solve):.1f} us, "
          f"p99 {np.percentile(solve, 99):.1f} us; fallbacks {fallbacks}")
    assert len(solve) > 0.9 * len(logs), "the QP ran"
    assert fallbacks == 0
