"""The `RunData` a bag of a run would give, from the in-process harness's TickLogs (no
rclpy), so that the metrics and checks read an in-process run exactly as a recorded one.

Per tick k (stamp t_k): /ground_truth/odom as the sim node publishes it (pose, twist in
base_link), /gait_state (gait, limited cmd_vel) of the FSM's state of tick k, /foot_contacts
(flag and world-frame force) and /cmd_vel at the sim time each event was applied. Not
produced: /odom (not built from the TickLogs yet), /leg_targets,
/force_distribution and the DDS publish times, so those metrics are null with their reason.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from scalf_tools.evaluation.run_data import Pose, RunData, Step, fall_detections


def ground_truth_pose(logs: Sequence[Any]) -> Pose:
    """/ground_truth/odom of the ticks: quaternion (x, y, z, w), twist in base_link."""
    from scalf_sim.sim_core import GroundTruth

    stamp = np.array([int(round(lg.t * 1e9)) for lg in logs], dtype=np.int64)
    quat_wxyz = np.array([lg.gt_quat for lg in logs], dtype=float)
    v_body = np.array([GroundTruth(lg.gt_position, lg.gt_quat, lg.gt_vel_world,
                                   lg.gt_ang_vel_body).lin_vel_body for lg in logs])
    return Pose("/ground_truth/odom", stamp * 1e-9, stamp,
                np.array([lg.gt_position for lg in logs], dtype=float),
                quat_wxyz[:, [1, 2, 3, 0]], v_body,
                np.array([lg.gt_ang_vel_body for lg in logs], dtype=float))


def run_data_from_logs(logs: Sequence[Any], events: Sequence[dict[str, Any]] = ()
                       ) -> RunData:
    """RunData of a harness run. `events`: applied events with `applied_at` [s], `action`
    and `value` (EventPlayer.applied); the cmd_vel ones become /cmd_vel."""
    gt = ground_truth_pose(logs)
    run = RunData(bag=None, topics={"/ground_truth/odom": len(logs)},  # type: ignore[arg-type]
                  gt=gt)
    gait = [(lg.t, lg.extra.get("gait")) for lg in logs if lg.extra.get("gait") is not None]
    if gait:
        t = np.array([g[0] for g in gait])
        run.gait = Step("/gait_state", t, np.array([[int(g[1].gait)] for g in gait], float))
        run.fall_detections = fall_detections(t, [g[1].fallen for g in gait],
                                              [g[1].fall_reason for g in gait])
        run.refs["/gait_state.cmd_vel"] = Step("/gait_state.cmd_vel", t, np.array(
            [list(g[1].cmd_vel) for g in gait], float))
        run.topics["/gait_state"] = len(gait)
    cmds = [e for e in events if e.get("action") == "cmd_vel"]
    if cmds:
        run.refs["/cmd_vel"] = Step("/cmd_vel", np.array([e["applied_at"] for e in cmds]),
                                    np.array([list(e["value"]) for e in cmds], float))
        run.topics["/cmd_vel"] = len(cmds)
    run.contacts_t = gt.t.copy()
    run.contacts_fz = np.array([lg.forces[:, 2] for lg in logs], dtype=float)
    run.contacts_flag = np.array([lg.contact for lg in logs], dtype=bool)
    run.topics["/foot_contacts"] = len(logs)
    return run
