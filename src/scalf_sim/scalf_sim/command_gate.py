"""What reaches the actuators (ROS-free): the sim's checks of /joint_commands and the e-stop.

`CommandGate.check` turns one command (joint names and efforts) into torques in JOINT_NAMES
order, or rejects it with a kind and one line of text:
- `names`: the names are not the 12 joints (any order is fine);
- `length`: the effort list is not as long as the name list;
- `nan` / `inf`: an effort is not finite;
- `huge`: an effort is beyond `reject_factor` times its joint's torque limit. A controller
  that asks for that is broken; efforts up to it are saturated by the actuators as usual.
The sim damps the joints for a rejected command's tick (the hydraulic valves closed).

The e-stop is a latch: `engage` closes the valves until `release`; while it is engaged
every command is replaced by damping. Both record the tick they happened at, so the sim can
say how many ticks the request took to act.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from scalf_description.params import JOINT_NAMES, joint_order

REJECT_KINDS = ("names", "length", "nan", "inf", "huge")


@dataclass(frozen=True)
class CommandVerdict:
    """One command checked: `tau` (JOINT_NAMES order) when accepted, else None with the
    rejection's `kind` (one of REJECT_KINDS) and `text` (one line)."""

    tau: np.ndarray | None
    kind: str = ""
    text: str = ""


class CommandGate:
    """Checks /joint_commands against the joint set and torque limits; holds the e-stop."""

    def __init__(self, torque_limits: Sequence[float], reject_factor: float) -> None:
        limits = np.asarray(torque_limits, dtype=float)
        if limits.shape != (len(JOINT_NAMES),) or not np.all(limits > 0.0):
            raise ValueError(f"torque_limits must be {len(JOINT_NAMES)} values > 0")
        if not (math.isfinite(reject_factor) and reject_factor >= 1.0):
            raise ValueError(f"reject_factor must be finite and >= 1, got {reject_factor}")
        self.limits = limits
        self.reject_factor = float(reject_factor)
        self.rejected = {k: 0 for k in REJECT_KINDS}
        self.estop_tick: int | None = None   # tick the e-stop was engaged at, None: released
        self._names: list[str] = list(JOINT_NAMES)
        self._index = np.arange(len(JOINT_NAMES))

    @property
    def estop(self) -> bool:
        """True while the e-stop is engaged."""
        return self.estop_tick is not None

    def engage(self, tick: int) -> bool:
        """Engage the e-stop at `tick`; False if it already was (the first tick stays)."""
        if self.estop_tick is not None:
            return False
        self.estop_tick = tick
        return True

    def release(self) -> bool:
        """Release the e-stop; False if it was not engaged."""
        was = self.estop_tick is not None
        self.estop_tick = None
        return was

    def check(self, names: Sequence[str], effort: Sequence[float]) -> CommandVerdict:
        """The torques of one command, or why it is rejected (counted per kind)."""
        names = list(names)
        if names != self._names:
            try:
                index = joint_order(names)
            except ValueError:
                return self._reject("names", f"/joint_commands must name the joints "
                                    f"{list(JOINT_NAMES)} (any order); got {names}")
            self._names, self._index = names, index
        if len(effort) != len(names):
            return self._reject("length", f"/joint_commands has {len(effort)} efforts for "
                                f"{len(names)} names")
        tau = np.asarray(effort, dtype=float)[self._index]
        if np.any(np.isnan(tau)):
            return self._reject("nan", "/joint_commands with a NaN effort")
        if np.any(np.isinf(tau)):
            return self._reject("inf", "/joint_commands with an infinite effort")
        over = np.abs(tau) > self.reject_factor * self.limits
        if np.any(over):
            j = int(np.argmax(np.abs(tau) / self.limits))
            return self._reject("huge", f"/joint_commands effort {tau[j]:.4g} N m on "
                                f"{JOINT_NAMES[j]} is beyond {self.reject_factor:g} x its "
                                f"torque limit {self.limits[j]:g} N m")
        return CommandVerdict(tau)

    def _reject(self, kind: str, text: str) -> CommandVerdict:
        self.rejected[kind] += 1
        return CommandVerdict(None, kind, text)
