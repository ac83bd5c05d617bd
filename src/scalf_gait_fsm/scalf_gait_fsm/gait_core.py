"""Gait state machine of SCalf-III (paper §2.2.1 eq. 1, §2.3.3, §2.3.4). No rclpy.

GaitFsm is the facade: it reads and checks the inputs of a control tick, runs the fall
monitor, and steps its collaborators in a fixed order:
`stability_monitor.StabilityMonitor` (the §2.3.4 conditions on the torso estimate),
`transition_policy.TransitionPolicy` (the gait wanted, the transitions, cmd_vel limiting)
and `leg_scheduler.LegScheduler` (the gait clock Phi merged with contact events, §2.3.3).
Eq. 1 is in `gait_timing`, the parameters in `gait_config`, the shared value types in
`gait_types`.

Frames REP-103 (z up), leg order RF, LF, RH, LH = 0..3, G1 = {LF, RH} = {1, 2},
G2 = {RF, LH} = {0, 3} (docs/conventions.md).
"""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from scalf_gait_fsm.fall_monitor import FallInput, FallMonitor
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_types import (
    _EPS, Gait, GaitFsmOutput, OdomState, RequestedGait, _parse_request)
from scalf_gait_fsm.leg_scheduler import LegScheduler
from scalf_gait_fsm.stability_monitor import StabilityMonitor
from scalf_gait_fsm.transition_policy import TransitionPolicy


class GaitFsm:
    """Time state machine from the step frequency merged with contact events (§2.3.3),
    cmd_vel limiting and trot <-> flying-trot transitions (§2.3.4).

    Call step() once per control tick with the latest inputs."""

    def __init__(self, config: GaitFsmConfig | Mapping[str, Any] | None = None) -> None:
        if config is None:
            config = GaitFsmConfig()
        elif not isinstance(config, GaitFsmConfig):
            config = GaitFsmConfig.from_mapping(config)
        config.validate()
        self.cfg = config
        self._scheduler = LegScheduler(config)
        self._request = _parse_request(config.initial_request)
        self._cmd_raw = (0.0, 0.0, 0.0)
        self._contacts = (True, True, True, True)
        self._warned: set[str] = set()
        self._monitor = StabilityMonitor(config)
        self._policy = TransitionPolicy(config, self._scheduler, self._monitor)
        self._last_t: float | None = None
        self._odom: OdomState | None = None
        self._fall = FallMonitor(config.fall_limits())

    # ------------------------------------------------------------------ public

    @property
    def gait(self) -> Gait:
        """Active gait."""
        return self._scheduler.gait

    @property
    def fallen(self) -> bool:
        """A fall is latched: the FSM stands and ignores gait requests until reset_fall()."""
        return self._fall.latched

    def reset_fall(self) -> str:
        """The operator's explicit reset of a latched fall; the gait stays STAND until the
        next request. Returns what it did, in one line."""
        if not self._fall.latched:
            return "no fall latched: nothing to reset"
        why = self._fall.reason
        self._fall.reset()
        self._policy.reason = f"fall reset by the operator (was: {why}): standing until a request"
        return self._policy.reason

    def step(self, t: float, dt: float, contacts4: Sequence[bool] | None,
             request: RequestedGait | int | str | None, cmd_vel3: Sequence[float] | None,
             odom_state: OdomState | None) -> GaitFsmOutput:
        """Advance by dt [s] to time t [s] and return the gait state.

        contacts4: per-leg contact flags (None keeps the last); request: gait request
        (None keeps the last); cmd_vel3: (vx, vy, wz) in base_link (None keeps the last;
        NaN / inf rejected); odom_state: torso estimate (None: unknown)."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"GaitFsm.step: dt must be finite and >= 0, got {dt}")
        if not math.isfinite(t):
            raise ValueError(f"GaitFsm.step: t must be finite, got {t}")
        warnings: list[str] = []
        events: list[str] = []
        if self._fall.latched and request is not None:
            self._warn("fallen_request", f"gait request {request!r} ignored: a fall is "
                       "latched, reset it first (reported once)", warnings)
            request = None
        self._read_inputs(contacts4, request, cmd_vel3, odom_state, warnings)
        fell = self._fall.update(t, _fall_input(odom_state, self._contacts))
        if fell:
            self._on_fall(fell, events)
        sched, policy = self._scheduler, self._policy
        self._monitor.update(t, self._odom)
        desired, why = policy.desired_gait(t, self._request, self._cmd_raw, self._odom)
        policy.plan_transition(desired, why, self._contacts, events)
        policy.limit_cmd(dt, self._cmd_raw)
        policy.progress_transition(dt, self._odom, events)
        sched.update_contact_timers(dt, self._contacts)
        if sched.gait != Gait.STAND:
            if sched.advance(dt, self._contacts, policy.trans, events):
                policy.switch_done()
        policy.check_stopped(events)
        sched.ramp_gains(dt)
        self._monitor.stamp(t)
        self._last_t = t
        return self._state(t, events, warnings)

    # ------------------------------------------------------------------ inputs

    def _warn(self, kind: str, text: str, warnings: list[str]) -> None:
        if kind not in self._warned:
            self._warned.add(kind)
            warnings.append(text)

    def _read_inputs(self, contacts4: Sequence[bool] | None, request: Any,
                     cmd_vel3: Sequence[float] | None, odom: OdomState | None,
                     warnings: list[str]) -> None:
        if contacts4 is not None:
            try:
                c = tuple(bool(x) for x in contacts4)
            except TypeError:
                c = ()
            if len(c) == 4:
                self._contacts = c  # type: ignore[assignment]
            else:
                self._warn("contacts", f"contacts must have 4 entries, got {contacts4!r}: "
                           "keeping the last contacts (reported once)", warnings)
        if request is not None:
            try:
                self._request = _parse_request(request)
            except ValueError:
                self._warn("request", f"invalid gait request {request!r}: keeping "
                           f"{self._request.name} (reported once)", warnings)
        if cmd_vel3 is not None:
            try:
                v = tuple(float(x) for x in cmd_vel3)
            except (TypeError, ValueError):
                v = ()
            if len(v) != 3:
                self._warn("cmd_vel_shape", f"cmd_vel must be (vx, vy, wz), got {cmd_vel3!r}:"
                           " keeping the last valid command (reported once)", warnings)
            elif any(math.isnan(x) for x in v):
                self._warn("cmd_vel_nan", "cmd_vel contains NaN: rejected, keeping the last "
                           "valid command (reported once)", warnings)
            elif any(math.isinf(x) for x in v):
                self._warn("cmd_vel_inf", "cmd_vel contains inf: rejected, keeping the last "
                           "valid command (reported once)", warnings)
            else:
                self._cmd_raw = v  # type: ignore[assignment]
        if odom is not None:
            try:
                ok = odom.is_finite()
            except (TypeError, ValueError):
                ok = False
            if ok:
                self._odom = odom
            else:
                self._odom = None
                self._warn("odom", "odom_state has non-finite values: treated as no odometry"
                           " (reported once)", warnings)
        else:
            self._odom = None

    def _on_fall(self, why: str, events: list[str]) -> None:
        """A fall latched: stand at once (no transition), with the request reset to STAND."""
        self._scheduler.gait = Gait.STAND
        self._policy.trans = None
        self._request = RequestedGait.STAND
        for leg in self._scheduler.legs:
            leg.stance, leg.held = True, False
        self._monitor.reset()
        self._policy.reason = f"fall: {why}"
        events.append(self._policy.reason)

    # ------------------------------------------------------------------ output

    def _state(self, t: float, events: list[str], warnings: list[str]) -> GaitFsmOutput:
        sched, policy = self._scheduler, self._policy
        tr = policy.trans
        rate = sched.clock_rate(tr)
        phases, rates = [], []
        for leg in sched.legs:
            phases.append(sched.leg_phase(leg))
            span = sched.seg_end(leg) - leg.seg_start
            held = leg.held or sched.gait == Gait.STAND or phases[-1] >= 1.0
            rates.append(0.0 if held or span <= _EPS else rate / span)
        tm = sched.timing
        cmd = policy.cmd_out
        return GaitFsmOutput(
            t=t, gait=sched.gait, requested=self._request, step_frequency=sched.f,
            clock_rate=rate, t_stand=tm.t_stand, t_swing=tm.t_swing, t_sky=tm.t_sky,
            v_takeoff=tm.v_to, v_touchdown=tm.v_td, cycle_phase=sched.phi % 1.0,
            stance=tuple(leg.stance for leg in sched.legs),  # type: ignore[arg-type]
            leg_phase=tuple(phases),  # type: ignore[arg-type]
            leg_phase_rate=tuple(rates),  # type: ignore[arg-type]
            gain_ramp=tuple(leg.gain for leg in sched.legs),  # type: ignore[arg-type]
            transition_in_progress=tr is not None,
            transition_target=tr.target if tr is not None else sched.gait,
            transition_reason=(f"{policy.refusal}; last: {policy.reason}" if policy.refusal
                               else policy.reason),
            cmd_vel=(cmd[0], cmd[1], cmd[2]),
            events=tuple(events), warnings=tuple(warnings),
            fallen=self._fall.latched, fall_reason=self._fall.reason,
        )


def _fall_input(odom: OdomState | None, contacts: Sequence[bool]) -> FallInput | None:
    """What the fall monitor judges: the estimate as given (a non-finite one is a
    divergence, not 'no estimate'), or None without one."""
    if odom is None:
        return None
    try:
        vals = [float(v) for v in (*odom.orientation, *odom.lin_vel)]
    except (TypeError, ValueError):
        vals = [math.nan]
    if all(math.isfinite(v) for v in vals):
        roll, pitch, _ = odom.rpy()
        speed = math.sqrt(sum(float(v) ** 2 for v in odom.lin_vel))
    else:
        roll = pitch = speed = math.nan
    h = odom.height_above_ground
    return FallInput(roll, pitch, None if h is None else float(h), speed, contacts)


__all__ = ["GaitFsm"]
