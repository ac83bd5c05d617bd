"""Fall detection from the robot's own estimate (ROS-free; GaitFsm runs it every step).

A fall is any of, from the estimator's output and the contact flags:
- tilt: |roll| or |pitch| above `fall_max_tilt`, held `fall_confirm_time`;
- height: height above the ground under the torso below `fall_min_height`, held
  `fall_confirm_time`;
- unloaded: no foot in contact for longer than `fall_unloaded_time` (a planned flight phase
  lasts t_sky, about 0.1 s);
- diverged: an estimate that is not finite, or a speed above `fall_max_speed`, held
  `fall_confirm_time`.
The first one latches: `latched` stays True, with its `reason` and the time it latched,
until `reset()`. For `reset_grace` after a reset the height and unloaded conditions are not
judged: a collapsed robot needs that long to stand up (tilt and divergence still are).
Nothing is judged before the estimate is ready (`update` with None).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence


@dataclass(frozen=True)
class FallLimits:
    """The fall thresholds (GaitFsmConfig's fall_* fields, config/gait_fsm.yaml)."""

    max_tilt: float          # [rad]
    min_height: float        # [m]
    unloaded_time: float     # [s]
    max_speed: float         # [m/s]
    confirm_time: float      # [s]
    reset_grace: float = 2.0  # [s]

    def validate(self) -> None:
        """Raise ValueError on thresholds that cannot describe a fall."""
        if not 0.0 < self.max_tilt < math.pi:
            raise ValueError("fall_max_tilt must be in (0, pi)")
        for name in ("min_height", "unloaded_time", "max_speed"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"fall_{name} must be > 0")
        if self.confirm_time < 0.0:
            raise ValueError("fall_confirm_time must be >= 0")
        if self.reset_grace < 0.0:
            raise ValueError("fall_reset_grace must be >= 0")


@dataclass(frozen=True)
class FallInput:
    """What one step knows: attitude [rad], height above ground [m] (None: not estimated),
    horizontal and vertical speed [m/s], and the four contact flags."""

    roll: float
    pitch: float
    height: float | None
    speed: float
    contacts: Sequence[bool]


class FallMonitor:
    """Latches the first fall condition that holds long enough (see the module doc)."""

    def __init__(self, limits: FallLimits) -> None:
        limits.validate()
        self.limits = limits
        self.latched = False
        self.reason = ""
        self.since: float | None = None       # time the fall latched [s]
        self._since: dict[str, float] = {}    # condition -> time it began to hold
        self._last_contact: float | None = None
        self._grace_from: float | None = None   # None: no reset grace; -inf: from next step

    def reset(self) -> None:
        """Clear the latch (an explicit operator reset); conditions are judged anew, height
        and unloaded feet after `reset_grace` from the next step."""
        self.latched, self.reason, self.since = False, "", None
        self._since.clear()
        self._last_contact = None
        self._grace_from = -math.inf

    def update(self, t: float, x: FallInput | None) -> str | None:
        """Judge time `t` [s]; the reason on the step the fall latches, else None."""
        if self.latched:
            return None
        if x is None:  # no ready estimate: nothing to judge, nothing held
            self._since.clear()
            self._last_contact = None
            return None
        lim = self.limits
        if self._grace_from == -math.inf:
            self._grace_from = t
        grace = self._grace_from is not None and t - self._grace_from < lim.reset_grace
        if any(x.contacts) or self._last_contact is None or grace:
            self._last_contact = t
        finite = all(math.isfinite(v) for v in (x.roll, x.pitch, x.speed)) and (
            x.height is None or math.isfinite(x.height))
        held = {
            "tilt": finite and max(abs(x.roll), abs(x.pitch)) > lim.max_tilt,
            "height": (finite and not grace and x.height is not None
                       and x.height < lim.min_height),
            "diverged": not finite or x.speed > lim.max_speed,
        }
        for kind, on in held.items():
            if not on:
                self._since.pop(kind, None)
                continue
            start = self._since.setdefault(kind, t)
            if t - start >= lim.confirm_time - 1e-9:
                return self._latch(t, self._text(kind, x))
        if t - self._last_contact > lim.unloaded_time + 1e-9:
            return self._latch(t, f"no foot in contact for {t - self._last_contact:.2f} s "
                               f"(> fall_unloaded_time {lim.unloaded_time:g} s)")
        return None

    def _text(self, kind: str, x: FallInput) -> str:
        lim = self.limits
        if kind == "tilt":
            return (f"tilt: roll {math.degrees(x.roll):.1f} deg, pitch "
                    f"{math.degrees(x.pitch):.1f} deg (> fall_max_tilt "
                    f"{math.degrees(lim.max_tilt):.0f} deg)")
        if kind == "height":
            return (f"height above ground {x.height:.2f} m (< fall_min_height "
                    f"{lim.min_height:g} m)")
        return (f"estimate diverged: speed {x.speed:.3g} m/s (> fall_max_speed "
                f"{lim.max_speed:g} m/s, or not finite)")

    def _latch(self, t: float, reason: str) -> str:
        self.latched, self.reason, self.since = True, reason, t
        return reason
