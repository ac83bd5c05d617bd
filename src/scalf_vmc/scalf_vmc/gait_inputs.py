"""What the VMC takes from the gait FSM and the planner of tick k-1 (no rclpy): the stance
mask, the swing foot targets and the torso targets. The VMC node (after its input policy:
staleness, the hold after joining a running graph) and the in-process harness both call
`vmc_gait_inputs`, so the two cannot disagree on this step."""
from __future__ import annotations

from typing import Any

import numpy as np

from scalf_vmc.bridge import velocity_force_scale
from scalf_vmc.interfaces import TorsoTargets, VmcFootTargets

ALL_STANCE = (True, True, True, True)


class VmcGaitInputs:
    """Turns a gait state (scalf_gait_fsm's GaitFsmOutput: `stance`, `step_frequency`,
    `t_stand`) and the planner's LegPlan (scalf_planner's: `swing`, `foot_position`,
    `foot_velocity` (4, 3), the torso targets) into the VmcCore.compute inputs. The
    returned VmcFootTargets and TorsoTargets are reused: valid until the next call."""

    def __init__(self) -> None:
        self.legs = VmcFootTargets(position=np.zeros((4, 3)), velocity=np.zeros((4, 3)))
        self.torso = TorsoTargets()

    def __call__(self, gait: Any | None, targets: Any | None
                 ) -> tuple[tuple[bool, ...], VmcFootTargets | None, TorsoTargets | None]:
        """(stance, legs, torso): the stance mask of `gait` (None: all four); with
        `targets` None no foot targets and no torso targets (a stand); foot targets only
        when a leg swings."""
        stance = ALL_STANCE if gait is None else tuple(bool(s) for s in gait.stance)
        if targets is None:
            return stance, None, None
        self.legs.position[:] = targets.foot_position
        self.legs.velocity[:] = targets.foot_velocity
        tt = self.torso
        tt.height, tt.height_rate = targets.height, targets.height_rate
        tt.vx, tt.vy, tt.yaw_rate = targets.vx, targets.vy, targets.yaw_rate
        tt.roll, tt.pitch = targets.roll, targets.pitch
        tt.velocity_force_scale = 1.0 if gait is None else velocity_force_scale(
            gait.step_frequency, gait.t_stand)
        return stance, (self.legs if any(targets.swing) else None), tt
