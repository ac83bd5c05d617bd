"""The converter of the estimate into scalf_msgs/TorsoState (no rclpy). The estimator node
fills its /torso_state with `fill_torso_state_msg`; the in-process harness fills the same
message from the same EstimatorOutput, and the consumers read it with their converters
(`scalf_gait_fsm.odom_state_msg`, `scalf_vmc.bridge.torso_estimate_from_msg`), so the FSM, the
planner and the VMC see there what they see over ROS."""
from __future__ import annotations

from typing import Any


def fill_torso_state_msg(msg: Any, out: Any, extra_faults: int = 0) -> Any:
    """Copy an EstimatorOutput into a scalf_msgs/TorsoState (its stamp is not set here);
    `extra_faults` are FAULT_* bits the node adds (e.g. FAULT_CONTACT)."""
    msg.ready = bool(out.ready)
    msg.stance = [bool(s) for s in out.stance]
    msg.slipping = [bool(s) for s in out.slipping]
    msg.height_above_ground = float(out.height_above_ground)
    msg.terrain_pitch = float(out.terrain_pitch)
    msg.position = [float(v) for v in out.position]
    q = out.quat_wxyz
    msg.orientation = [float(q[1]), float(q[2]), float(q[3]), float(q[0])]
    vb = out.velocity_body
    msg.velocity_body.x, msg.velocity_body.y, msg.velocity_body.z = (float(v) for v in vb)
    msg.angular_velocity = [float(v) for v in out.angular_velocity_body]
    msg.faults = int(out.faults) | extra_faults
    return msg
