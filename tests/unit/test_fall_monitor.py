"""Fall detection (scalf_gait_fsm.fall_monitor) and the gait FSM's fall latch."""

from __future__ import annotations

import math

import pytest

from scalf_gait_fsm.fall_monitor import FallInput, FallLimits, FallMonitor
from scalf_gait_fsm.gait_config import GaitFsmConfig
from scalf_gait_fsm.gait_core import GaitFsm
from scalf_gait_fsm.gait_types import Gait, OdomState, rpy_to_quat

LIM = FallLimits(max_tilt=0.9, min_height=0.45, unloaded_time=0.5, max_speed=10.0,
                 confirm_time=0.1)
DT = 0.002
DOWN = (True,) * 4


def _x(roll=0.0, pitch=0.0, height=0.81, speed=1.0, contacts=DOWN) -> FallInput:
    return FallInput(roll, pitch, height, speed, contacts)


def _run(mon: FallMonitor, x: FallInput, seconds: float, t0: float = 0.0):
    """Feed x for `seconds`; (time of the latch, reason) or (None, None)."""
    for k in range(int(round(seconds / DT))):
        t = t0 + k * DT
        why = mon.update(t, x)
        if why:
            return t, why
    return None, None


@pytest.mark.parametrize("x, word", [
    (_x(roll=1.2), "tilt"), (_x(pitch=-1.0), "tilt"), (_x(height=0.3), "height above ground"),
    (_x(speed=25.0), "diverged"), (_x(speed=math.nan), "diverged"),
])
def test_each_condition_latches_after_the_confirm_time(x, word) -> None:
    mon = FallMonitor(LIM)
    assert _run(mon, _x(), 1.0) == (None, None), "a normal stance is no fall"
    t, why = _run(mon, x, 1.0, t0=1.0)
    assert t == pytest.approx(1.0 + LIM.confirm_time, abs=1.5 * DT) and word in why
    assert mon.latched and mon.since == t and mon.reason == why
    assert _run(mon, _x(), 0.5, t0=2.0) == (None, None) and mon.latched, "latched"


def test_a_short_excursion_is_no_fall_and_the_timer_restarts() -> None:
    mon = FallMonitor(LIM)
    for k in range(10):  # 0.08 s tilted, 0.02 s level, ten times
        assert _run(mon, _x(roll=1.2), 0.08, t0=k * 0.1) == (None, None)
        assert _run(mon, _x(), 0.02, t0=k * 0.1 + 0.08) == (None, None)
    assert not mon.latched


def test_unloaded_feet_latch_after_the_unloaded_time_but_a_flight_does_not() -> None:
    mon = FallMonitor(LIM)
    air = _x(contacts=(False,) * 4)
    for k in range(10):  # 0.11 s flights between 0.22 s stances
        assert _run(mon, air, 0.11, t0=k * 0.33) == (None, None)
        assert _run(mon, _x(), 0.22, t0=k * 0.33 + 0.11) == (None, None)
    t, why = _run(mon, air, 1.0, t0=3.3)   # the last stance tick was 3.298 s
    assert t == pytest.approx(3.298 + LIM.unloaded_time + DT, abs=1.5 * DT)
    assert "no foot in contact" in why


def test_no_estimate_is_not_judged_and_reset_clears() -> None:
    mon = FallMonitor(LIM)
    for k in range(500):
        assert mon.update(k * DT, None) is None
    _run(mon, _x(height=0.2), 0.5)
    assert mon.latched
    mon.reset()
    assert not mon.latched and mon.reason == "" and mon.since is None
    assert _run(mon, _x(), 0.5, t0=5.0) == (None, None)


@pytest.mark.parametrize("field, value", [("max_tilt", 0.0), ("max_tilt", 4.0),
                                          ("min_height", 0.0), ("unloaded_time", -1.0),
                                          ("max_speed", 0.0), ("confirm_time", -0.1)])
def test_bad_limits_are_refused(field, value) -> None:
    kw = {**LIM.__dict__, field: value}
    with pytest.raises(ValueError):
        FallMonitor(FallLimits(**kw))
    with pytest.raises(ValueError, match="fall_"):
        GaitFsmConfig(**{f"fall_{field}": value}).validate()


def _odom(roll: float = 0.0, height: float = 0.81) -> OdomState:
    return OdomState(position=(0.0, 0.0, 0.8), orientation=rpy_to_quat(roll, 0.0, 0.0),
                     lin_vel=(0.5, 0.0, 0.0), height_above_ground=height)


def test_the_fsm_stands_at_once_on_a_fall_ignores_requests_and_resets() -> None:
    fsm = GaitFsm(GaitFsmConfig())
    t, gs = 0.0, None
    gs = fsm.step(t, DT, DOWN, "trot", (0.5, 0.0, 0.0), _odom())
    for k in range(1, 1000):
        t = k * DT
        gs = fsm.step(t, DT, None, None, None, _odom())
    assert gs.gait == Gait.TROT and not gs.fallen, "trotting before the fall"
    fell_at = None
    for k in range(1000, 1200):  # rolled over: 1.5 rad
        t = k * DT
        gs = fsm.step(t, DT, None, None, None, _odom(roll=1.5, height=0.3))
        if gs.fallen and fell_at is None:
            fell_at = t
            assert gs.gait == Gait.STAND and all(gs.stance) and not gs.transition_in_progress
            assert gs.transition_reason.startswith("fall: ") and gs.fall_reason
    assert fell_at == pytest.approx(1000 * DT + 0.1, abs=1.5 * DT)
    gs = fsm.step(t + DT, DT, None, "flying_trot", None, _odom(roll=1.5, height=0.3))
    assert gs.fallen and gs.gait == Gait.STAND
    assert any("ignored: a fall is latched" in w for w in gs.warnings)
    assert "no fall latched" in GaitFsm(GaitFsmConfig()).reset_fall()
    assert "fall reset by the operator" in fsm.reset_fall() and not fsm.fallen
    for k in range(200):  # upright again, no new request: it stands
        gs = fsm.step(t + (k + 2) * DT, DT, None, None, None, _odom())
    assert not gs.fallen and gs.gait == Gait.STAND and gs.fall_reason == ""
    for k in range(400):  # a new request is taken
        gs = fsm.step(t + (k + 300) * DT, DT, None, "trot" if k == 0 else None, None, _odom())
    assert gs.gait == Gait.TROT


def test_after_a_reset_a_collapsed_robot_has_the_grace_time_to_stand_up() -> None:
    mon = FallMonitor(LIM)
    _run(mon, _x(height=0.3), 0.5)
    assert mon.latched and "height" in mon.reason
    mon.reset()
    t, _ = _run(mon, _x(height=0.3), LIM.reset_grace - 0.01, t0=1.0)
    assert t is None and not mon.latched, "height is not judged during the grace"
    t, why = _run(mon, _x(height=0.3), 0.5, t0=1.0 + LIM.reset_grace)
    assert t is not None and "height" in why, "still down after the grace: latched again"
    mon.reset()
    t, why = _run(mon, _x(roll=2.0, height=0.3), 0.5, t0=10.0)
    assert t == pytest.approx(10.0 + LIM.confirm_time, abs=1.5 * DT) and "tilt" in why, \
        "tilt is judged during the grace"
