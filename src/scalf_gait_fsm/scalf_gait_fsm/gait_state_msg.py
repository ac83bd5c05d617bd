"""The converter of scalf_msgs/GaitState (no rclpy): the core `GaitFsmOutput` into the message
and back. The gait FSM node fills its /gait_state with `fill_gait_state_msg`; the planner
and the VMC nodes read theirs with `gait_state_from_msg`, and the in-process harness passes
its GaitFsmOutput through both, so the cores see there exactly what a subscriber sees: the
message's fields, without the ones it does not carry (`clock_rate`, `leg_phase_rate`,
`transition_target`, `events`, `warnings`: None or empty, as the core's defaults)."""
from __future__ import annotations

from typing import Any

from scalf_gait_fsm.gait_types import Gait, GaitFsmOutput, RequestedGait


def fill_gait_state_msg(msg: Any, gs: GaitFsmOutput) -> Any:
    """Copy a core GaitFsmOutput into a scalf_msgs/GaitState (its stamp is not set here)."""
    msg.gait = int(gs.gait)
    msg.requested = int(gs.requested)
    msg.step_frequency = float(gs.step_frequency)
    msg.t_stand, msg.t_swing, msg.t_sky = float(gs.t_stand), float(gs.t_swing), float(gs.t_sky)
    msg.v_takeoff, msg.v_touchdown = float(gs.v_takeoff), float(gs.v_touchdown)
    msg.cycle_phase = float(gs.cycle_phase)
    msg.stance = [bool(s) for s in gs.stance]
    msg.leg_phase = [float(x) for x in gs.leg_phase]
    msg.gain_ramp = [float(x) for x in gs.gain_ramp]
    msg.transition_in_progress = bool(gs.transition_in_progress)
    msg.transition_reason = str(gs.transition_reason)
    msg.cmd_vel.linear.x, msg.cmd_vel.linear.y = float(gs.cmd_vel[0]), float(gs.cmd_vel[1])
    msg.cmd_vel.angular.z = float(gs.cmd_vel[2])
    msg.fallen = bool(gs.fallen)
    msg.fall_reason = str(gs.fall_reason)
    return msg


def gait_state_from_msg(msg: Any, t: float) -> GaitFsmOutput:
    """The core GaitFsmOutput of a scalf_msgs/GaitState at time `t` [s] (its stamp). ValueError
    names a `gait` or `requested` value that is none of the message's constants."""
    c = msg.cmd_vel
    try:
        gait, requested = Gait(int(msg.gait)), RequestedGait(int(msg.requested))
    except ValueError:
        raise ValueError(f"/gait_state: gait {msg.gait} / requested {msg.requested} is not "
                         "one of STAND, TROT, FLYING_TROT (AUTO: requested only)") from None
    return GaitFsmOutput(
        t=t, gait=gait, requested=requested,
        step_frequency=float(msg.step_frequency), t_stand=float(msg.t_stand),
        t_swing=float(msg.t_swing), t_sky=float(msg.t_sky), v_takeoff=float(msg.v_takeoff),
        v_touchdown=float(msg.v_touchdown), cycle_phase=float(msg.cycle_phase),
        stance=tuple(bool(s) for s in msg.stance),  # type: ignore[arg-type]
        leg_phase=tuple(float(x) for x in msg.leg_phase),  # type: ignore[arg-type]
        gain_ramp=tuple(float(x) for x in msg.gain_ramp),  # type: ignore[arg-type]
        transition_in_progress=bool(msg.transition_in_progress),
        transition_reason=str(msg.transition_reason),
        cmd_vel=(float(c.linear.x), float(c.linear.y), float(c.angular.z)),
        fallen=bool(msg.fallen), fall_reason=str(msg.fall_reason))
