"""Trot and flying trot over ROS: all five nodes started with `ros2 run`, lockstep, flat
ground (issues 6 and 7), and the in-process harness gives the same trajectory bit for bit.

The controller's gait behaviour (trot speed steps, the 3.2 m/s flying trot, trot in place,
lateral, yaw and reverse tracking, round trips, AUTO, an early touch-down on a block) runs in
the in-process harness (tests/unit/test_gaits_inprocess.py), tied to this graph by the
identity test below; the paper's transitions scenario runs over ROS too
(tests/integration/test_scenarios.py)."""

from __future__ import annotations

import numpy as np

from graph_helpers import QOS, Operator, ns_of, start_graph
from harness import wait_for
from scalf_msgs.msg import GaitRequest, GaitState


def test_in_process_harness_matches_ros_in_trot(graph, probe) -> None:
    """Stand, trot at 0.8 m/s, then flying trot, with the gait FSM and the planner in the
    loop: the in-process harness, given the requests and the command at the ticks the FSM
    applied them over ROS, gives the ROS torso trajectory bit for bit (the message
    converters and the VMC's gait-input step are the nodes' own)."""
    from scalf_tools.inprocess import InProcessHarness

    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS)
    # The probe has the run from its first tick, and the VMC starts after the FSM's and the
    # planner's publishers exist (a VMC that waited input_wait for a FSM still starting
    # would make the gait start depend on scheduling: a CI run showed 4.8 mm).
    start_graph(graph, probe)
    op.wait_until(0.5, 60.0)
    op.gait(GaitRequest.TROT)
    wait_for(lambda: getattr(probe.last("/gait_state"), "gait", None) == GaitState.TROT,
             60.0, "the FSM in trot")
    op.wait_until(op.clock() + 0.2)
    op.cmd(0.8)
    op.wait_until(op.clock() + 1.5)
    # the switch to flying trot runs the FSM's time accelerator (clock_rate, which
    # /gait_state does not carry)
    op.gait(GaitRequest.FLYING_TROT)
    wait_for(lambda: getattr(probe.last("/gait_state"), "gait", None) == GaitState.FLYING_TROT,
             60.0, "the FSM in flying trot")
    t_end = op.clock() + 1.0
    op.wait_until(t_end)
    gait = sorted({ns_of(m): m for m in probe.snapshot("/gait_state")}.items())
    k_req = next(k for k, m in gait if m.requested == GaitState.TROT)
    k_cmd = next(k for k, m in gait if m.cmd_vel.linear.x > 0.0)
    k_fly = next(k for k, m in gait if m.requested == GaitState.FLYING_TROT)
    gt = {ns_of(m): m for m in probe.snapshot("/ground_truth/odom")}
    h = InProcessHarness(spawn="stand")
    h.request = "stand"   # the FSM's initial_request, as the in-process scenario runner
    ros, local, ticks = [], [], []
    n = int(t_end * 500)
    for _ in range(n):
        k = h.tick_index * h.period_ns
        if k == k_req:
            h.request = "trot"
        if k == k_cmd:
            h.cmd_vel = (0.8, 0.0, 0.0)
        if k == k_fly:
            h.request = "flying_trot"
        log = h.tick()
        if k in gt:
            p = gt[k].pose.pose.position
            ros.append((p.x, p.y, p.z))
            local.append(log.gt_position)
            ticks.append(k)
    ros_a, local_a = np.array(ros), np.array(local)
    diff = np.abs(ros_a - local_a).max(axis=1)
    moved = float(ros_a[-1, 0] - ros_a[0, 0])
    first = ticks[int(np.argmax(diff > 1e-9))] * 1e-9 if (diff > 1e-9).any() else None
    flying = sum(1 for k, m in gait if m.gait == GaitState.FLYING_TROT)
    print(f"trot in-process vs ROS over {len(ros)} ticks (trot at {k_req * 1e-9:.3f} s, "
          f"command at {k_cmd * 1e-9:.3f} s, flying trot at {k_fly * 1e-9:.3f} s, "
          f"{flying} ticks in it): moved {moved:.3f} m, max torso position "
          f"difference {diff.max():.3e} m, first over 1e-9 m at {first} s")
    assert len(ros) >= n - 5 and ticks[0] == 0, "the probe has the run from its first tick"
    assert moved > 1.0, "the stimulus: the robot trotted forward"
    assert flying > 200, "the stimulus: the switch to flying trot"
    assert diff.max() == 0.0
