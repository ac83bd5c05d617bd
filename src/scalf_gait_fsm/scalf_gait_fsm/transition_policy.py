"""Gait transitions of the gait FSM: which gait is wanted, and running the switch (SCalf-III
paper §2.3.4: speed reduced first, the new gait's timing computed, a time accelerator
until the next pair touch-down), plus the cmd_vel limiting per gait. No rclpy.

TransitionPolicy owns the transition in progress, the limited command and the last
transition reason; it acts on the leg scheduler's gait clock and asks the stability
monitor for the §2.3.4 conditions. The request, the raw command, the contacts and the
torso estimate are passed in per call.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_types import _EPS, _GAIT_TEXT, Gait, OdomState, RequestedGait
from scalf_gait_fsm.leg_scheduler import LegScheduler
from scalf_gait_fsm.stability_monitor import StabilityMonitor


@dataclass
class _Transition:
    kind: str          # "stop" or "gait"
    source: Gait
    target: Gait
    reason: str
    stage: str = "slowing"   # gait: slowing -> accelerating; stop: slowing -> waiting
    settle: float = 0.0


def _speed(cmd_raw: Sequence[float]) -> float:
    return math.hypot(cmd_raw[0], cmd_raw[1])


class TransitionPolicy:
    """Chooses the gait (request, auto mode, safety, steadiness) and runs the transitions
    stand -> trot, trot <-> flying trot and trot -> stand (§2.3.4)."""

    def __init__(self, cfg: GaitFsmConfig, scheduler: LegScheduler,
                 monitor: StabilityMonitor) -> None:
        self.cfg = cfg
        self._sched = scheduler
        self._monitor = monitor
        self.cmd_out = [0.0, 0.0, 0.0]          # (vx, vy, wz) after limiting
        self.trans: _Transition | None = None   # transition in progress
        self.reason = "initial: stand"          # last transition
        self.refusal = ""                       # refusal of this step ('' if none)
        self._unsafe_since: float | None = None
        self._slow_since: float | None = None

    # ------------------------------------------------------------------ decisions

    def desired_gait(self, t: float, request: RequestedGait, cmd_raw: Sequence[float],
                     odom: OdomState | None) -> tuple[Gait, str]:
        """Gait wanted now from the request, auto mode and the safety conditions."""
        c = self.cfg
        req = request
        g = self.trans.target if self.trans is not None else self._sched.gait
        self.refusal = ""
        auto = req == RequestedGait.AUTO
        if auto:
            speed = _speed(cmd_raw)
            moving = max(speed, abs(cmd_raw[2])) > c.auto_stand_speed
            if moving:
                self._slow_since = None
            elif self._slow_since is None:
                self._slow_since = t
            if g == Gait.STAND:
                want = Gait.TROT if moving else Gait.STAND
                why = "auto: command above auto_stand_speed" if moving else ""
            elif g == Gait.TROT:
                if speed > c.auto_up_speed:
                    want, why = Gait.FLYING_TROT, (f"auto: speed {speed:.2f} > auto_up_speed "
                                                   f"{c.auto_up_speed:.2f} m/s")
                elif (not moving and self._slow_since is not None
                      and t - self._slow_since >= c.auto_stand_delay - _EPS):
                    want, why = Gait.STAND, "auto: command at rest"
                else:
                    want, why = Gait.TROT, ""
            else:
                if speed < c.auto_down_speed:
                    want, why = Gait.TROT, (f"auto: speed {speed:.2f} < auto_down_speed "
                                            f"{c.auto_down_speed:.2f} m/s")
                else:
                    want, why = Gait.FLYING_TROT, ""
        else:
            want = Gait(int(req))
            why = f"request {_GAIT_TEXT[want]}"
        if want != Gait.FLYING_TROT:
            self._unsafe_since = None
            return want, why
        # flying trot wanted: safety and steadiness
        if self._sched.gait == Gait.STAND:
            return Gait.TROT, "flying trot requested from stand: trot first"
        if self._sched.gait == Gait.FLYING_TROT and self.trans is None:
            unsafe = self._monitor.unsafe_reason(odom, self._sched.f)
            if unsafe and (auto or c.safety_in_manual):
                if self._unsafe_since is None:
                    self._unsafe_since = t
                if t - self._unsafe_since >= c.safety_debounce - _EPS:
                    return Gait.TROT, f"safety: {unsafe}"
            else:
                self._unsafe_since = None
            return Gait.FLYING_TROT, why
        self._unsafe_since = None
        if self.trans is not None and self.trans.target == Gait.FLYING_TROT:
            # keep going unless it became unsafe
            unsafe = self._monitor.unsafe_reason(odom, self._sched.f)
            if unsafe:
                return Gait.TROT, f"safety: {unsafe}"
            return Gait.FLYING_TROT, why
        steady = self._monitor.steady_reason(t, odom, self._sched.f)
        if steady:
            self.refusal = f"flying trot refused: {steady}"
            return Gait.TROT, self.refusal
        return Gait.FLYING_TROT, why + ", steady trot"

    def plan_transition(self, desired: Gait, why: str, contacts: Sequence[bool],
                        events: list[str]) -> None:
        """Start, cancel or keep transitions towards the desired gait."""
        tr = self.trans
        if tr is not None:
            if tr.target == desired:
                return
            if tr.kind == "stop" or tr.target == Gait.FLYING_TROT:
                self.reason = (f"cancelled {_GAIT_TEXT[tr.source]} -> "
                               f"{_GAIT_TEXT[tr.target]}: {why}")
                events.append(self.reason)
                self.trans = None
                tr = None
            else:
                return  # flying trot -> trot always completes
        cur = self._sched.gait
        if desired == cur:
            return
        if cur == Gait.STAND:
            self._start_trot(why, contacts, events)
            return
        if desired == Gait.STAND:
            if cur == Gait.FLYING_TROT:
                self._begin(Gait.TROT, f"stand requested: flying trot -> trot first ({why})",
                            events)
            else:
                self.trans = _Transition("stop", cur, Gait.STAND, f"trot -> stand: {why}")
                self.reason = self.trans.reason
                events.append(self.reason)
            return
        self._begin(desired, why, events)

    def _begin(self, target: Gait, why: str, events: list[str]) -> None:
        try:
            self.cfg.timing(target)  # the new gait's timing is computed first
        except ValueError as e:
            self.refusal = f"{_GAIT_TEXT[target]} refused: {e}"
            return
        self.trans = _Transition("gait", self._sched.gait, target,
                                 f"{_GAIT_TEXT[self._sched.gait]} -> {_GAIT_TEXT[target]}: {why}")
        self.reason = self.trans.reason
        events.append(self.reason)

    def _start_trot(self, why: str, contacts: Sequence[bool], events: list[str]) -> None:
        """Stand -> trot: G1 lifts at its nominal lift-off boundary, G2 starts its stance."""
        self._sched.start_trot(contacts)
        self._monitor.reset()
        self.reason = f"stand -> trot: {why}"
        events.append(self.reason)

    # ------------------------------------------------------------------ command

    def limit_cmd(self, dt: float, cmd_raw: Sequence[float]) -> None:
        """Clamp to the gait limits (and the transition speed), then rate-limit."""
        c = self.cfg
        tr = self.trans
        if self._sched.gait == Gait.STAND or (tr is not None and tr.kind == "stop"):
            target = [0.0, 0.0, 0.0]
        else:
            lo, hi, vy_max, wz_max = c.limits(self._sched.gait)
            if tr is not None:  # both gaits' limits during a switch
                lo2, hi2, vy2, wz2 = c.limits(tr.target)
                lo, hi = max(lo, lo2), min(hi, hi2)
                vy_max, wz_max = min(vy_max, vy2), min(wz_max, wz2)
            vx, vy, wz = cmd_raw
            target = [min(max(vx, lo), hi), min(max(vy, -vy_max), vy_max),
                      min(max(wz, -wz_max), wz_max)]
            if tr is not None:
                n = math.hypot(target[0], target[1])
                if n > c.transition_speed:
                    target[0] *= c.transition_speed / n
                    target[1] *= c.transition_speed / n
        acc = (c.accel_vx, c.accel_vy, c.accel_wz)
        for k in range(3):
            step = acc[k] * dt
            self.cmd_out[k] += min(max(target[k] - self.cmd_out[k], -step), step)

    # ------------------------------------------------------------------ running it

    def progress_transition(self, dt: float, odom: OdomState | None,
                            events: list[str]) -> None:
        tr = self.trans
        if tr is None or tr.stage != "slowing":
            return
        c = self.cfg
        if tr.kind == "stop":
            if max(abs(v) for v in self.cmd_out) <= c.stop_speed:
                tr.stage = "waiting"
            return
        if (tr.target == Gait.TROT and c.terrain_exit_immediate
                and self._monitor.terrain_steep(odom)):
            # the slope is at most ~1 m ahead: no time to slow down first
            tr.stage = "accelerating"
            events.append(f"{self._monitor.terrain_reason(odom)}: no speed reduction, time "
                          f"accelerator x{c.time_accelerator:g} until the next pair "
                          "touch-down")
            return
        if math.hypot(self.cmd_out[0], self.cmd_out[1]) <= c.transition_speed + 1e-9:
            tr.settle += dt
            if tr.settle >= c.transition_settle_time - _EPS:
                tr.stage = "accelerating"
                events.append(f"speed reduced: time accelerator x{c.time_accelerator:g} "
                              "until the next pair touch-down")
        else:
            tr.settle = 0.0

    def switch_done(self) -> None:
        """The leg scheduler applied the target gait's timing at the pair touch-down
        boundary (LegScheduler.advance returned True): the transition is over."""
        self.trans = None
        self._monitor.reset()

    def check_stopped(self, events: list[str]) -> None:
        tr = self.trans
        if tr is None or tr.kind != "stop" or tr.stage != "waiting":
            return
        if all(leg.stance for leg in self._sched.legs):
            self._sched.gait = Gait.STAND
            self.trans = None
            self._monitor.reset()
            for leg in self._sched.legs:
                leg.held = False
            self.reason = f"{tr.reason}; stopped with both pairs down"
            events.append(self.reason)


__all__ = ["TransitionPolicy"]
