"""Unit tests of scalf_gait_fsm.gait_core: eq. 1 and the gait state machine."""
from __future__ import annotations

import math
from dataclasses import fields
from pathlib import Path
from typing import Callable

import pytest
import yaml
from scipy.integrate import solve_ivp

from scalf_gait_fsm.gait_config import (
    GaitFsmConfig,
    default_config_path,
    load_gait_fsm_config,
)
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_timing import flight_timing, heights_from_velocities
from scalf_gait_fsm.gait_types import (
    G1,
    G2,
    Gait,
    GaitFsmOutput,
    OdomState,
    RequestedGait,
    quat_to_rpy,
    rpy_to_quat,
)
from scalf_gait_fsm.terrain_ahead import TerrainAheadConfig, load_terrain_ahead_config

DT = 0.002
G = 9.81


# --------------------------------------------------------------------------- eq. 1


@pytest.mark.parametrize("f", [0.8, 1.5, 2.5])
def test_trot_is_the_zero_flight_case(f: float) -> None:
    tm = flight_timing(f, 0.0, 0.0)
    assert tm.t_sky == 0.0
    assert tm.t_stand == pytest.approx(1.0 / (2.0 * f))
    assert tm.t_swing == pytest.approx(1.0 / (2.0 * f))
    assert tm.v_to == 0.0 and tm.v_td == 0.0


@pytest.mark.parametrize("f,H_p,H_to", [(1.5, 0.02, 0.01), (1.2, 0.05, 0.0),
                                        (1.0, 0.04, 0.04), (2.0, 0.01, 0.005)])
def test_flight_timing_matches_ballistic_flight(f: float, H_p: float, H_to: float) -> None:
    """A body leaving H_to at v_to rises to H_p and falls to 0 (touch-down) in t_sky."""
    tm = flight_timing(f, H_p, H_to, G)
    assert tm.v_to >= 0.0 and tm.v_td < 0.0  # z up: up at take-off, down at touch-down

    def rhs(_t: float, s: list[float]) -> list[float]:
        return [s[1], -G]

    def land(_t: float, s: list[float]) -> float:
        return s[0]
    land.terminal = True  # type: ignore[attr-defined]
    land.direction = -1  # type: ignore[attr-defined]
    sol = solve_ivp(rhs, (0.0, 2.0), [H_to, tm.v_to], events=land, max_step=1e-3,
                    rtol=1e-10, atol=1e-12, dense_output=True)
    t_land = sol.t_events[0][0]
    assert t_land == pytest.approx(tm.t_sky, abs=1e-6)
    assert sol.y_events[0][0][1] == pytest.approx(tm.v_td, abs=1e-6)
    peak = max(sol.sol(t)[0] for t in [i * t_land / 2000 for i in range(2001)])
    assert peak == pytest.approx(H_p, abs=1e-6)  # rises by H_p - H_to above take-off
    assert tm.t_stand + tm.t_swing == pytest.approx(1.0 / f)  # 1/f - t_stand = t_swing
    assert tm.t_swing - tm.t_stand == pytest.approx(2.0 * tm.t_sky)
    assert heights_from_velocities(tm.v_to, tm.v_td, G) == pytest.approx((H_p, H_to))


@pytest.mark.parametrize("args,match", [
    ((1.5, 0.2, 0.0), "does not fit in the cycle"),
    ((1.5, 0.01, 0.02), "must be >= take-off"),
    ((1.5, 0.02, -0.01), "H_to must be >= 0"),
    ((0.0, 0.0, 0.0), "f must be > 0"),
    ((float("nan"), 0.0, 0.0), "finite"),
])
def test_flight_timing_rejects_bad_input(args: tuple[float, float, float], match: str) -> None:
    with pytest.raises(ValueError, match=match):
        flight_timing(*args)


def test_quaternion_round_trip_and_pitch_sign() -> None:
    r, p, y = 0.1, -0.2, 0.3
    assert quat_to_rpy(rpy_to_quat(r, p, y)) == pytest.approx((r, p, y))
    # REP-103: positive pitch turns x towards -z (nose down)
    w, x, yq, z = rpy_to_quat(0.0, 0.3, 0.0)
    fx = (1 - 2 * (yq * yq + z * z), 2 * (x * yq + w * z), 2 * (x * z - w * yq))
    assert fx[2] < 0.0


# --------------------------------------------------------------------------- helpers


def steady_odom(st: GaitFsmOutput | None, roll: float = 0.0, pitch: float = 0.0,
                terrain: float | None = 0.0) -> OdomState:
    v = st.cmd_vel if st is not None else (0.0, 0.0, 0.0)
    return OdomState(orientation=rpy_to_quat(roll, pitch, 0.0), lin_vel=(v[0], v[1], 0.0),
                     ang_vel=(0.0, 0.0, v[2]), terrain_inclination=terrain)


class Runner:
    """Steps a GaitFsm with ideal contacts (a foot is on the ground while in stance)."""

    def __init__(self, cfg: GaitFsmConfig | None = None) -> None:
        self.fsm = GaitFsm(cfg or GaitFsmConfig())
        self.t = 0.0
        self.st: GaitFsmOutput | None = None
        self.log: list[GaitFsmOutput] = []

    def run(self, seconds: float, request: RequestedGait | int | str | None,
            cmd: tuple[float, ...] | None,
            odom: Callable[[Runner], OdomState | None] = lambda r: steady_odom(r.st),
            contacts: Callable[[Runner], tuple[bool, ...]] | None = None,
            until: Callable[[GaitFsmOutput], bool] | None = None) -> GaitFsmOutput:
        for _ in range(int(round(seconds / DT))):
            self.t += DT
            c = contacts(self) if contacts else (self.st.stance if self.st else (True,) * 4)
            self.st = self.fsm.step(self.t, DT, c, request, cmd, odom(self))
            self.log.append(self.st)
            if until is not None and until(self.st):
                break
        assert self.st is not None
        return self.st


def pair_stance(st: GaitFsmOutput, pair: tuple[int, int]) -> bool:
    a, b = (st.stance[i] for i in pair)
    assert a == b, f"legs of pair {pair} disagree: {st.stance}"
    return a


# --------------------------------------------------------------------------- trot clock


def test_stand_to_trot_lifts_one_pair_at_a_boundary() -> None:
    r = Runner()
    st = r.run(0.1, RequestedGait.STAND, (0.0, 0.0, 0.0))
    assert st.gait == Gait.STAND and all(st.stance) and st.clock_rate == 0.0
    st = r.run(DT, RequestedGait.TROT, (0.0, 0.0, 0.0))
    assert st.gait == Gait.TROT
    assert not pair_stance(st, G1) and pair_stance(st, G2)
    assert st.leg_phase[1] < 0.01 and st.leg_phase[0] < 0.01
    assert "stand -> trot" in st.transition_reason


def test_trot_pairs_alternate_at_half_period_and_never_both_swing() -> None:
    cfg = GaitFsmConfig()
    f = cfg.trot_step_frequency
    r = Runner(cfg)
    r.run(4.0, RequestedGait.TROT, (0.5, 0.0, 0.0))
    trot = [s for s in r.log if s.gait == Gait.TROT]
    switches = [s.t for a, s in zip(trot, trot[1:]) if pair_stance(a, G1) != pair_stance(s, G1)]
    assert len(switches) >= 11
    gaps = [b - a for a, b in zip(switches, switches[1:])]
    assert max(abs(g - 0.5 / f) for g in gaps) <= DT + 1e-9
    for s in trot:
        assert pair_stance(s, G1) or pair_stance(s, G2), f"both pairs in swing at {s.t}"
        assert pair_stance(s, G1) != pair_stance(s, G2) or s.t in switches
        assert all(0.0 <= p <= 1.0 for p in s.leg_phase)
    assert trot[-1].t_stand == pytest.approx(0.5 / f) and trot[-1].t_sky == 0.0


def test_flying_trot_has_flight_phases_of_t_sky() -> None:
    cfg = GaitFsmConfig()
    r = Runner(cfg)
    r.run(2.5, RequestedGait.TROT, (1.0, 0.0, 0.0))
    r.run(2.5, RequestedGait.FLYING_TROT, (2.0, 0.0, 0.0))
    ft = [s for s in r.log if s.gait == Gait.FLYING_TROT and not s.transition_in_progress]
    assert ft, "never reached flying trot"
    t_sky = cfg.timing(Gait.FLYING_TROT).t_sky
    runs, n = [], 0
    for s in ft[5:]:
        if s.flight:
            n += 1
        elif n:
            runs.append(n * DT)
            n = 0
    assert len(runs) >= 4
    assert all(abs(d - t_sky) <= 2 * DT for d in runs), (runs, t_sky)
    assert all(s.t_sky == pytest.approx(t_sky) for s in ft)


# --------------------------------------------------------------------------- contact merging


def _trotting(cfg: GaitFsmConfig | None = None) -> Runner:
    r = Runner(cfg)
    r.run(1.0, RequestedGait.TROT, (0.3, 0.0, 0.0))
    return r


def test_early_touchdown_switches_that_leg_to_stance() -> None:
    cfg = GaitFsmConfig()
    r = _trotting(cfg)
    leg = next(i for i in range(4) if not r.st.stance[i] and r.st.leg_phase[i] < 0.2)
    # contact early in swing (foot still leaving the ground) is ignored ...
    r.run(0.03, RequestedGait.TROT, None,
          contacts=lambda rr: tuple(s or i == leg for i, s in enumerate(rr.st.stance)))
    assert not r.st.stance[leg]
    r.run(1.0, RequestedGait.TROT, None, until=lambda s: s.leg_phase[leg] >= 0.7)
    partner = next(j for pair in (G1, G2) for j in pair if leg in pair and j != leg)
    assert not r.st.stance[leg] and not r.st.stance[partner]
    # ... but a contact in the late swing is a touch-down, before the timer
    st = r.run(DT, RequestedGait.TROT, None,
               contacts=lambda rr: tuple(s or i == leg for i, s in enumerate(rr.st.stance)))
    assert st.stance[leg] and not st.stance[partner]
    assert any("early touch-down" in e for e in st.events)
    g0 = st.gain_ramp[leg]
    st = r.run(DT, RequestedGait.TROT, None)
    assert st.gain_ramp[leg] == pytest.approx(g0 + DT / cfg.gain_ramp_time_touchdown)


def test_early_liftoff_advances_to_swing_after_debounce() -> None:
    cfg = GaitFsmConfig()
    r = _trotting(cfg)
    r.run(1.0, RequestedGait.TROT, None,
          until=lambda s: s.stance[0] and 0.1 < s.leg_phase[0] < 0.15)
    leg, partner = 0, 3

    def lose(rr: Runner) -> tuple[bool, ...]:
        return tuple(s and i != leg for i, s in enumerate(rr.st.stance))
    n_short = int(cfg.early_liftoff_debounce / DT) - 2
    st = r.run(n_short * DT, RequestedGait.TROT, None, contacts=lose)
    assert st.stance[leg], "switched before the debounce"
    st = r.run(4 * DT, RequestedGait.TROT, None, contacts=lose)
    assert not st.stance[leg] and st.stance[partner]
    assert any("early lift-off" in e for s in r.log[-4:] for e in s.events)


def test_late_touchdown_waits_and_the_stance_pair_holds_in_trot() -> None:
    """A swing leg with no contact at its timer waits (up to late_touchdown_wait); in trot
    the stance pair does not lift meanwhile, so both pairs are never in swing."""
    wait = 0.05
    r = _trotting(GaitFsmConfig(late_touchdown_wait=wait))
    r.run(1.0, RequestedGait.TROT, None,
          until=lambda s: not s.stance[1] and 0.3 < s.leg_phase[1] < 0.6)
    n0 = len(r.log)

    def no_lf(rr: Runner) -> tuple[bool, ...]:  # feet land at the end of swing; LF: a hole
        st = rr.st
        return tuple((s or st.leg_phase[i] >= 1.0) and i != 1 for i, s in enumerate(st.stance))
    r.run(0.6, RequestedGait.TROT, None, contacts=no_lf)
    log = r.log[n0:]
    for s in log:
        assert pair_stance(s, G2) or (s.stance[1] and s.stance[2]), f"both swing at {s.t}"
    k_end = next(k for k, s in enumerate(log) if s.leg_phase[1] == 1.0)  # LF's timer
    k_rh = next(k for k, s in enumerate(log) if s.stance[2])  # RH lands on time
    k_lf = next(k for k, s in enumerate(log) if s.stance[1])  # LF after the wait
    assert 0 <= k_rh - k_end <= 2
    assert (k_lf - k_end) * DT == pytest.approx(wait, abs=2 * DT)
    assert all(log[k].leg_phase[1] == 1.0 and log[k].leg_phase_rate[1] == 0.0
               for k in range(k_rh, k_lf))
    assert all(pair_stance(log[k], G2) for k in range(k_rh, k_lf))  # G2 held down
    assert not pair_stance(log[k_lf + 1], G2)  # then it lifts
    assert any("late touch-down timeout lf" in e for e in log[k_lf].events)


def test_gain_ramp_is_linear_over_the_ramp_time() -> None:
    T_lo, T_td = 0.04, 0.08
    r = _trotting(GaitFsmConfig(gain_ramp_time_liftoff=T_lo, gain_ramp_time_touchdown=T_td))
    r.run(1.0, RequestedGait.TROT, None, until=lambda s: s.stance[1] and s.leg_phase[1] > 0.5)
    assert r.st.gain_ramp[1] == 1.0
    n0 = len(r.log)
    r.run(0.8, RequestedGait.TROT, None)
    log = r.log[n0:]
    k0 = next(k for k, s in enumerate(log) if not s.stance[1])
    k1 = next(k for k, s in enumerate(log) if k > k0 and s.stance[1])
    for j in range(k1 - k0):  # stance -> swing: 1 -> 0 in T_lo
        assert log[k0 + j].gain_ramp[1] == pytest.approx(max(0.0, 1.0 - (j + 1) * DT / T_lo))
    for j in range(len(log) - k1):  # swing -> stance: 0 -> 1 in T_td
        if not log[k1 + j].stance[1]:
            break
        assert log[k1 + j].gain_ramp[1] == pytest.approx(min(1.0, (j + 1) * DT / T_td))
    assert j > T_td / DT


# --------------------------------------------------------------------------- cmd_vel


def test_cmd_vel_clamped_and_rate_limited() -> None:
    cfg = GaitFsmConfig()
    r = _trotting(cfg)
    prev = r.st.cmd_vel
    r.run(DT, RequestedGait.TROT, (10.0, -10.0, 10.0))
    d = [abs(a - b) for a, b in zip(r.st.cmd_vel, prev)]
    assert d == pytest.approx([cfg.accel_vx * DT, cfg.accel_vy * DT, cfg.accel_wz * DT])
    st = r.run(4.0, RequestedGait.TROT, (10.0, -10.0, 10.0))
    assert st.cmd_vel == pytest.approx((cfg.trot_vx_max, -cfg.trot_vy_max, cfg.trot_wz_max))
    steps = [abs(b.cmd_vel[0] - a.cmd_vel[0]) for a, b in zip(r.log, r.log[1:])]
    assert max(steps) <= cfg.accel_vx * DT + 1e-12


def test_cmd_vel_in_stand_is_zero() -> None:
    r = Runner()
    st = r.run(0.5, RequestedGait.STAND, (1.0, 0.2, 0.3))
    assert st.cmd_vel == (0.0, 0.0, 0.0)


def test_nan_and_inf_rejected_keep_last_valid_warn_once_per_kind() -> None:
    r = _trotting()
    r.run(2.0, RequestedGait.TROT, (0.4, 0.1, 0.0))
    before = r.st.cmd_vel
    st = r.run(DT, RequestedGait.TROT, (float("nan"), 0.0, 0.0))
    assert len(st.warnings) == 1 and "NaN" in st.warnings[0]
    st = r.run(0.5, RequestedGait.TROT, (0.0, float("nan"), 0.0))
    assert all(not s.warnings for s in r.log[-int(0.5 / DT):])
    assert st.cmd_vel == pytest.approx(before)  # the last valid command is kept
    st = r.run(DT, RequestedGait.TROT, (float("inf"), 0.0, 0.0))
    assert len(st.warnings) == 1 and "inf" in st.warnings[0]
    st = r.run(DT, RequestedGait.TROT, (0.0, 0.0, float("-inf")))
    assert not st.warnings and st.cmd_vel == pytest.approx(before)


def test_bad_request_and_contacts_warn_once_and_keep_the_last() -> None:
    r = _trotting()
    st = r.run(DT, "gallop", None)
    assert st.gait == Gait.TROT and st.requested == RequestedGait.TROT
    assert len(st.warnings) == 1 and "gallop" in st.warnings[0]
    st = r.run(DT, 7, None)
    assert not st.warnings and st.requested == RequestedGait.TROT
    st = r.run(DT, "flying_trot", None, contacts=lambda rr: (True, False))
    assert st.requested == RequestedGait.FLYING_TROT
    assert len(st.warnings) == 1 and "4 entries" in st.warnings[0]


# --------------------------------------------------------------------------- transitions


def test_manual_flying_trot_slows_down_and_switches_at_a_touchdown_boundary() -> None:
    cfg = GaitFsmConfig()
    r = Runner(cfg)
    r.run(4.0, RequestedGait.TROT, (2.0, 0.0, 0.0))
    assert r.st.cmd_vel[0] == pytest.approx(2.0)
    n0 = len(r.log)
    r.run(3.0, RequestedGait.FLYING_TROT, (2.0, 0.0, 0.0))
    log = r.log[n0:]
    i = next(k for k, s in enumerate(log) if s.gait == Gait.FLYING_TROT)
    before, at = log[i - 1], log[i]
    assert before.transition_in_progress and before.transition_target == Gait.FLYING_TROT
    assert math.hypot(*at.cmd_vel[:2]) <= cfg.transition_speed + 1e-9  # speed reduced first
    assert before.clock_rate == pytest.approx(cfg.trot_step_frequency * cfg.time_accelerator)
    half = (at.cycle_phase % 0.5)
    assert min(half, 0.5 - half) * 1.0 <= cfg.flying_trot_step_frequency * DT * 1.01
    assert any("switched to flying trot" in e for e in at.events)
    assert "trot -> flying trot" in at.transition_reason
    assert r.st.gait == Gait.FLYING_TROT and r.st.cmd_vel[0] > cfg.transition_speed
    for s in log:  # pairs stay consistent through the switch
        pair_stance(s, G1)
        pair_stance(s, G2)


def _auto_to_flying() -> Runner:
    r = Runner()
    r.run(8.0, RequestedGait.AUTO, (2.5, 0.0, 0.0),
          until=lambda s: s.gait == Gait.FLYING_TROT and not s.transition_in_progress)
    return r


def test_auto_switches_up_to_flying_trot_when_fast_and_steady() -> None:
    r = _auto_to_flying()
    assert r.st.gait == Gait.FLYING_TROT
    assert "auto: speed" in r.st.transition_reason and "auto_up_speed" in r.st.transition_reason
    # it trotted (steady window) before switching
    trot_time = sum(DT for s in r.log if s.gait == Gait.TROT)
    assert trot_time >= GaitFsmConfig().steady_window


def test_auto_hysteresis_and_switch_down_on_speed() -> None:
    cfg = GaitFsmConfig()
    r = _auto_to_flying()
    mid = 0.5 * (cfg.auto_up_speed + cfg.auto_down_speed)
    st = r.run(3.0, RequestedGait.AUTO, (mid, 0.0, 0.0))
    assert st.gait == Gait.FLYING_TROT  # between the thresholds: stays
    st = r.run(4.0, RequestedGait.AUTO, (1.0, 0.0, 0.0),
               until=lambda s: s.gait == Gait.TROT)
    assert st.gait == Gait.TROT
    assert "auto: speed 1.00 < auto_down_speed" in st.transition_reason
    st = r.run(3.0, RequestedGait.AUTO, (mid, 0.0, 0.0))
    assert st.gait == Gait.TROT  # between the thresholds: stays


@pytest.mark.parametrize("odom_kw,needle", [
    ({"terrain": 0.2}, "psi_limp"),
    ({"roll": 0.05}, "theta_limr"),
    ({"pitch": -0.05}, "theta_limp"),
])
def test_auto_switches_down_for_safety(odom_kw: dict, needle: str) -> None:
    r = _auto_to_flying()
    st = r.run(4.0, RequestedGait.AUTO, (2.5, 0.0, 0.0),
               odom=lambda rr: steady_odom(rr.st, **odom_kw),
               until=lambda s: s.gait == Gait.TROT)
    assert st.gait == Gait.TROT
    assert "safety" in st.transition_reason and needle in st.transition_reason


def test_unsafe_manual_flying_trot_is_refused_with_a_reason() -> None:
    cfg = GaitFsmConfig()
    r = _trotting(cfg)
    r.run(3.0, RequestedGait.TROT, (1.0, 0.0, 0.0))

    # A slow sway of 0.045 rad > theta_limp is not steady. (An oscillation at the stride
    # frequency is part of a steady gait: the conditions use the one-cycle moving average.)
    def wobbly(rr: Runner) -> OdomState:
        return steady_odom(rr.st, pitch=0.045 * math.sin(2 * math.pi * 0.4 * rr.t))
    r.run(3.0, RequestedGait.TROT, (1.0, 0.0, 0.0), odom=wobbly)  # the sway fills the window
    st = r.run(3.0, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0), odom=wobbly)
    assert all(s.gait == Gait.TROT for s in r.log[-int(3.0 / DT):])
    assert "flying trot refused" in st.transition_reason
    assert "pitch" in st.transition_reason and "theta_limp" in st.transition_reason
    # a drifting velocity is not steady either
    def drifting(rr: Runner) -> OdomState:
        return OdomState(lin_vel=(1.0 + 0.3 * math.sin(4 * rr.t), 0.0, 0.0),
                         terrain_inclination=0.0)
    r.run(2.0, RequestedGait.TROT, (1.0, 0.0, 0.0), odom=drifting)
    st = r.run(1.5, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0), odom=drifting)
    assert st.gait == Gait.TROT and "v_lim" in st.transition_reason
    # terrain too steep: refused too
    st = r.run(0.5, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0),
               odom=lambda rr: steady_odom(rr.st, terrain=0.3))
    assert st.gait == Gait.TROT and "psi_limp" in st.transition_reason
    # once safe and steady, the same request is obeyed
    st = r.run(5.0, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0),
               until=lambda s: s.gait == Gait.FLYING_TROT)
    assert st.gait == Gait.FLYING_TROT


def test_flying_trot_from_stand_goes_through_trot() -> None:
    r = Runner()
    st = r.run(DT, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0))
    assert st.gait == Gait.TROT and "trot first" in st.transition_reason
    st = r.run(0.5, RequestedGait.FLYING_TROT, (1.0, 0.0, 0.0))
    assert st.gait == Gait.TROT and "not yet steady" in st.transition_reason


def test_stop_is_smooth_and_ends_with_both_pairs_down() -> None:
    cfg = GaitFsmConfig()
    r = Runner(cfg)
    r.run(3.0, RequestedGait.TROT, (1.0, 0.0, 0.0))
    n0 = len(r.log)
    st = r.run(4.0, RequestedGait.STAND, (1.0, 0.0, 0.0), until=lambda s: s.gait == Gait.STAND)
    assert st.gait == Gait.STAND and all(st.stance)
    assert "stopped with both pairs down" in st.transition_reason
    log = r.log[n0:]
    assert all(pair_stance(s, G1) or pair_stance(s, G2) for s in log)
    assert max(abs(v) for v in log[-2].cmd_vel) <= cfg.stop_speed
    assert st.cmd_vel[0] <= cfg.stop_speed
    st = r.run(0.5, RequestedGait.STAND, (1.0, 0.0, 0.0))
    assert st.cmd_vel == (0.0, 0.0, 0.0) and all(st.stance)


def test_stand_request_in_flying_trot_goes_via_trot() -> None:
    r = _auto_to_flying()
    n0 = len(r.log)
    st = r.run(8.0, RequestedGait.STAND, (2.5, 0.0, 0.0), until=lambda s: s.gait == Gait.STAND)
    assert st.gait == Gait.STAND
    gaits = [s.gait for s in r.log[n0:]]
    assert Gait.TROT in gaits
    assert gaits.index(Gait.TROT) < gaits.index(Gait.STAND)


# --------------------------------------------------------------------------- config


# The worktree's file (an installed share file may be another checkout's).
CONFIG = Path(__file__).resolve().parents[2] / "src/scalf_gait_fsm/config/gait_fsm.yaml"


def test_yaml_has_every_parameter_and_matches_defaults() -> None:
    data = yaml.safe_load(CONFIG.read_text())
    params = data["/**"]["ros__parameters"]
    # one file for the FSM and the range sensor converter (scalf_gait_fsm.terrain_ahead)
    assert set(params) == ({f.name for f in fields(GaitFsmConfig)}
                           | {f.name for f in fields(TerrainAheadConfig)})
    assert load_gait_fsm_config(CONFIG) == GaitFsmConfig()
    assert load_terrain_ahead_config(CONFIG) == TerrainAheadConfig()
    assert default_config_path().name == CONFIG.name


def test_config_rejects_unknown_and_inconsistent_values() -> None:
    with pytest.raises(ValueError, match="unknown"):
        GaitFsmConfig.from_mapping({"theta_limpp": 0.1})
    with pytest.raises(ValueError, match="does not fit"):
        GaitFsmConfig.from_mapping({"flying_trot_peak_height": 0.5})
    with pytest.raises(ValueError, match="hysteresis"):
        GaitFsmConfig.from_mapping({"auto_down_speed": 2.0, "auto_up_speed": 1.8})
    with pytest.raises(ValueError):
        GaitFsm().step(0.0, -1.0, None, None, None, None)
