"""Per-leg phase machinery of the gait FSM: the gait clock merged with contact events
(SCalf-III paper §2.3.3) and the timing switch at a pair touch-down boundary (§2.3.4).
No rclpy.

Gait clock: a continuous cycle counter Phi (cycles) advances at f (times the time
accelerator during a transition). G1 nominally touches down at integer Phi, G2 half a cycle
later; each stance lasts the duty d = t_stand * f cycles, each swing the rest. Contact
events move single legs off this schedule (early touch-down, early lift-off, §2.3.3).
LegScheduler owns the active gait, its eq. 1 timing, f, Phi and the legs; the transition
in progress (owned by the transition policy) and the contacts are passed in per call.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_types import _EPS, _GAIT_TEXT, G1, G2, LEG_NAMES, Gait

if TYPE_CHECKING:
    from scalf_gait_fsm.transition_policy import _Transition

# Nominal touch-down of each leg in cycles: G1 at integer Phi, G2 half a cycle later.
LEG_OFFSET: tuple[float, ...] = (0.5, 0.0, 0.0, 0.5)


def _other_pair(leg: int) -> tuple[int, int]:
    return G2 if leg in G1 else G1


@dataclass
class _Leg:
    stance: bool = True
    seg_start: float = 0.0    # Phi where the current stance / swing began
    td_nominal: float = 0.0   # nominal touch-down of this stance, or ending this swing
    held: bool = False        # past the timer boundary, waiting (contact / other pair)
    had_contact: bool = False
    no_contact_time: float = 0.0
    gain: float = 1.0


class LegScheduler:
    """Gait clock Phi and the four legs' stance / swing segments (§2.3.3)."""

    def __init__(self, cfg: GaitFsmConfig) -> None:
        self.cfg = cfg
        self.gait = Gait.STAND                  # active gait
        self.timing = cfg.timing(Gait.TROT)     # eq. 1 timing of the active gait
        self.f = cfg.frequency(Gait.TROT)       # f [Hz] of the active gait
        self.phi = 0.0                          # Phi [cycles]
        self.legs = [_Leg() for _ in range(4)]

    def start_trot(self, contacts: Sequence[bool]) -> None:
        """Stand -> trot: G1 lifts at its nominal lift-off boundary, G2 starts its stance."""
        self.timing = self.cfg.timing(Gait.TROT)
        self.f = self.cfg.frequency(Gait.TROT)
        d = self.duty()
        base = math.floor(self.phi) + 1.0
        self.phi = base + d
        for i, leg in enumerate(self.legs):
            leg.stance, leg.held = True, False
            leg.had_contact = contacts[i]
            leg.no_contact_time = 0.0
            if LEG_OFFSET[i] == 0.0:
                leg.td_nominal, leg.seg_start = base, base
            else:
                leg.td_nominal, leg.seg_start = base + 0.5, self.phi
        self.gait = Gait.TROT

    def duty(self) -> float:
        return self.timing.t_stand * self.f

    def _is_trot_duty(self) -> bool:
        return self.duty() >= 0.5 - 1e-9

    def clock_rate(self, tr: _Transition | None) -> float:
        """d(Phi)/dt [1/s], with tr the transition in progress (None: none)."""
        if self.gait == Gait.STAND:
            return 0.0
        if tr is not None and tr.kind == "gait" and tr.stage == "accelerating":
            return self.f * self.cfg.time_accelerator
        return self.f

    def update_contact_timers(self, dt: float, contacts: Sequence[bool]) -> None:
        for i, leg in enumerate(self.legs):
            if contacts[i]:
                leg.no_contact_time = 0.0
                if leg.stance:
                    leg.had_contact = True
            else:
                leg.no_contact_time += dt

    def advance(self, dt: float, contacts: Sequence[bool], tr: _Transition | None,
                events: list[str]) -> bool:
        """Advance Phi by dt and process the legs. Returns True if the transition tr reached
        its pair touch-down boundary and the new gait's timing now applies (tr is done)."""
        rate = self.clock_rate(tr)
        if tr is not None and tr.kind == "gait" and tr.stage == "accelerating":
            boundary = math.floor(self.phi * 2.0 + 1e-9) / 2.0 + 0.5
            if self.phi + rate * dt >= boundary - _EPS:
                used = (boundary - self.phi) / rate
                self.phi = boundary
                self._process_legs(rate, dt, contacts, tr, events)
                self._switch_timing(tr, events)
                self.phi += self.clock_rate(None) * max(0.0, dt - used)
                self._process_legs(self.clock_rate(None), dt, contacts, None, events)
                return True
        self.phi += rate * dt
        self._process_legs(rate, dt, contacts, tr, events)
        return False

    def _switch_timing(self, tr: _Transition, events: list[str]) -> None:
        """Apply the new gait's timing at a pair touch-down boundary (§2.3.4)."""
        self.gait = tr.target
        self.timing = self.cfg.timing(tr.target)
        self.f = self.cfg.frequency(tr.target)
        msg = f"switched to {_GAIT_TEXT[tr.target]} at cycle phase {self.phi % 1.0:.3f}"
        events.append(msg)

    def seg_end(self, leg: _Leg) -> float:
        return leg.td_nominal + self.duty() if leg.stance else leg.td_nominal

    def leg_phase(self, leg: _Leg) -> float:
        if self.gait == Gait.STAND:
            return 0.0
        end = self.seg_end(leg)
        span = end - leg.seg_start
        if span <= _EPS:
            return 1.0
        return min(1.0, max(0.0, (self.phi - leg.seg_start) / span))

    def _liftoff_allowed(self, i: int, tr: _Transition | None) -> bool:
        if tr is not None and tr.kind == "stop" and tr.stage == "waiting":
            return False
        if self._is_trot_duty():
            return all(self.legs[j].stance for j in _other_pair(i))
        return True

    def _process_legs(self, rate: float, dt: float, contacts: Sequence[bool],
                      tr: _Transition | None, events: list[str]) -> None:
        c = self.cfg
        phi = self.phi
        for _ in range(4):
            changed = False
            for i, leg in enumerate(self.legs):  # touch-downs first
                if leg.stance:
                    continue
                end = leg.td_nominal
                contact = contacts[i]
                if phi < end - _EPS:
                    if contact and self.leg_phase(leg) >= c.early_touchdown_phase:
                        self._to_stance(leg, phi, contact)
                        events.append(f"early touch-down {LEG_NAMES[i]}")
                        changed = True
                    continue
                waited = (phi - end) / rate if rate > 0.0 else 0.0
                if contact or waited >= c.late_touchdown_wait - _EPS:
                    if not contact and c.late_touchdown_wait > 0.0:
                        events.append(f"late touch-down timeout {LEG_NAMES[i]}")
                    self._to_stance(leg, phi if leg.held else end, contact)
                    changed = True
                else:
                    leg.held = True
            for i, leg in enumerate(self.legs):  # then lift-offs
                if not leg.stance:
                    continue
                end = leg.td_nominal + self.duty()
                if phi < end - _EPS:
                    if leg.had_contact and leg.no_contact_time >= c.early_liftoff_debounce \
                            and not contacts[i]:
                        self._to_swing(leg, phi)
                        events.append(f"early lift-off {LEG_NAMES[i]}")
                        changed = True
                    continue
                if self._liftoff_allowed(i, tr):
                    self._to_swing(leg, phi if leg.held else end)
                    changed = True
                else:
                    leg.held = True
            if not changed:
                break

    def _to_stance(self, leg: _Leg, start: float, contact: bool) -> None:
        leg.stance, leg.held, leg.seg_start = True, False, start
        leg.had_contact = contact
        leg.no_contact_time = 0.0

    def _to_swing(self, leg: _Leg, start: float) -> None:
        leg.stance, leg.held, leg.seg_start = False, False, start
        leg.td_nominal += 1.0
        leg.had_contact = False

    def ramp_gains(self, dt: float) -> None:
        c = self.cfg
        for leg in self.legs:
            if leg.stance:
                T = c.gain_ramp_time_touchdown
                leg.gain = 1.0 if T <= 0.0 else min(1.0, leg.gain + dt / T)
            else:
                T = c.gain_ramp_time_liftoff
                leg.gain = 0.0 if T <= 0.0 else max(0.0, leg.gain - dt / T)


__all__ = ["LEG_OFFSET", "LegScheduler"]
