"""The gait FSM's and the planner's reading of scalf_msgs/TorsoState (no rclpy): the
estimate as the cores' OdomState. Both nodes and the in-process harness use it."""
from __future__ import annotations

from typing import Any

from scalf_gait_fsm.gait_types import OdomState
from scalf_gait_fsm.terrain_ahead import TerrainReading


def odom_state_from_msg(ts: Any, terrain: TerrainReading | None = None,
                        feet_body: Any = None) -> OdomState:
    """OdomState from a /torso_state (the /odom estimate, twist in base_link), with the
    terrain inclination of `terrain` (None: not measured) and the feet in the body frame
    (None: not known)."""
    p, o = ts.position, ts.orientation
    v, w = ts.velocity_body, ts.angular_velocity
    return OdomState(position=(float(p[0]), float(p[1]), float(p[2])),
                     orientation=(float(o[3]), float(o[0]), float(o[1]), float(o[2])),
                     lin_vel=(v.x, v.y, v.z),
                     ang_vel=(float(w[0]), float(w[1]), float(w[2])),
                     terrain_inclination=terrain.inclination if terrain else None,
                     feet_body=feet_body,
                     terrain_ahead_known=terrain.ahead_known if terrain else False,
                     height_above_ground=float(ts.height_above_ground))
