"""The converter of scalf_msgs/LegTargets (no rclpy): the planner core's `LegPlan` into
the message and back. The planner node fills its /leg_targets with `fill_leg_targets_msg`;
the VMC node reads it with `leg_targets_from_msg`, and the in-process harness passes the
planner's output through both, so the VMC sees there what a subscriber sees: the message's
fields (the core's `roll_rate`, `pitch_rate`, `terrain_pitch` and `placement` are not
carried: their defaults)."""
from __future__ import annotations

from typing import Any

import numpy as np

from scalf_planner.planner_core import LegPlan


def fill_leg_targets_msg(msg: Any, lt: LegPlan) -> Any:
    """Copy a core LegPlan into a scalf_msgs/LegTargets (its stamp is not set here)."""
    msg.swing = [bool(s) for s in lt.swing]
    for i in range(4):
        p, v = msg.foot_position[i], msg.foot_velocity[i]
        p.x, p.y, p.z = (float(x) for x in lt.foot_position[i])
        v.x, v.y, v.z = (float(x) for x in lt.foot_velocity[i])
    msg.height, msg.height_rate = float(lt.height), float(lt.height_rate)
    msg.vx, msg.vy, msg.yaw_rate = float(lt.vx), float(lt.vy), float(lt.yaw_rate)
    msg.roll, msg.pitch = float(lt.roll), float(lt.pitch)
    return msg


def leg_targets_from_msg(msg: Any, t: float) -> LegPlan:
    """The core LegPlan of a scalf_msgs/LegTargets at time `t` [s] (its stamp)."""
    return LegPlan(
        t=t, swing=tuple(bool(s) for s in msg.swing),  # type: ignore[arg-type]
        foot_position=np.array([(p.x, p.y, p.z) for p in msg.foot_position], dtype=float),
        foot_velocity=np.array([(v.x, v.y, v.z) for v in msg.foot_velocity], dtype=float),
        height=float(msg.height), height_rate=float(msg.height_rate), vx=float(msg.vx),
        vy=float(msg.vy), roll=float(msg.roll), pitch=float(msg.pitch),
        yaw_rate=float(msg.yaw_rate))
