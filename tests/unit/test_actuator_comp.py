"""Compensation of the actuators' torque lag (scalf_vmc.actuator_comp): the lead filter and
the torque loop on the measured effort."""

import numpy as np
import pytest

from scalf_sim.actuator_model import HydraulicActuator
from scalf_vmc.actuator_comp import TorqueLead, TorqueLoop


def _lagged_step(lead: TorqueLead | None, T: float, dt: float, n: int) -> np.ndarray:
    """A unit step command through the filter (if any) and a first-order lag T."""
    z, out = np.zeros(12), []
    if lead is not None:
        lead.apply(np.zeros(12), dt)              # at rest before the step
    for _ in range(n):
        u = np.ones(12)
        y = lead.apply(u, dt) if lead is not None else u
        z = z + dt / (T + dt) * (y - z)          # backward Euler, as the filter
        out.append(z[0])
    return np.array(out)


def test_lead_cancels_a_first_order_lag() -> None:
    dt, T = 0.002, 0.015
    n = int(round(T / dt))                        # one time constant
    plain = _lagged_step(None, T, dt, n)
    led = _lagged_step(TorqueLead(T, 0.2), T, dt, n)
    assert plain[-1] == pytest.approx(1 - np.exp(-1), abs=0.03)
    assert led[-1] > 0.95                         # lag a T = 3 ms instead of 15 ms
    assert np.all(led <= 1.0 + 1e-9)              # no overshoot when T matches


def test_lead_passes_constants_and_can_be_off() -> None:
    f = TorqueLead(0.015, 0.2)
    for _ in range(5):
        y = f.apply(np.full(12, 3.0), 0.002).copy()
    assert np.allclose(y, 3.0)
    off = TorqueLead(0.0, 0.2)
    assert not off.enabled and np.allclose(off.apply(np.full(12, 2.0), 0.002), 2.0)
    with pytest.raises(ValueError, match="ratio"):
        TorqueLead(0.015, 0.0)
    with pytest.raises(ValueError, match=">= 0"):
        TorqueLead(-1.0, 0.2)


def _closed_loop_step(gain: float, actuator: HydraulicActuator | None, n: int) -> np.ndarray:
    """Joint 0's torque for a unit step command through TorqueLoop (all legs in stance),
    the effort read at the end of each control period (2 physics steps), as the sim does.
    actuator None: a perfect torque source (the `ideal` sim applies the command at once)."""
    loop, eff, out = TorqueLoop(gain, gain), np.zeros(12), []
    for _ in range(n):
        u = loop.apply(np.ones(12), eff, [True] * 4)
        if actuator is None:
            eff = np.clip(u, -1e3, 1e3)
        else:
            actuator.command(u)
            for _ in range(2):
                eff = actuator.step().copy()
        out.append(eff[0])
    return np.array(out)


def _hydraulic() -> HydraulicActuator:
    return HydraulicActuator(0.015, 1, np.full(12, 100.0), 0.001)   # the realistic profile


def test_torque_loop_speeds_up_a_lagging_actuator() -> None:
    n = 40                                            # 80 ms at 500 Hz
    plain = _closed_loop_step(0.0, _hydraulic(), n)
    looped = _closed_loop_step(2.0, _hydraulic(), n)
    t63 = [int(np.argmax(y > 1 - np.exp(-1))) for y in (plain, looped)]
    assert t63[0] >= 7                                # 15 ms lag + 2 ms delay: 8 ticks
    assert t63[1] <= 3                                # about T / (1 + K) + the delay
    assert looped[-1] == pytest.approx(1.0, abs=1e-3)  # no steady-state error
    assert looped.max() < 1.1


def test_torque_loop_on_a_perfect_torque_source_needs_a_gain_below_one() -> None:
    stable = _closed_loop_step(0.5, None, 40)
    assert stable[-1] == pytest.approx(1.0, abs=1e-3)
    unstable = _closed_loop_step(2.0, None, 40)       # pole at -K
    assert np.abs(unstable).max() >= 1e3              # ran into the clip


def test_torque_loop_gain_by_stance_flag_and_bad_readings() -> None:
    loop = TorqueLoop(2.0, 0.5)
    tau = loop.apply(np.ones(12), np.zeros(12), [True, False, True, False])
    assert np.allclose(tau.reshape(4, 3)[:, 0], [3.0, 1.5, 3.0, 1.5])
    assert np.allclose(loop.apply(np.ones(12), None, [True] * 4), 1.0)   # no reading
    off = TorqueLoop(0.0, 0.0)
    assert not off.enabled
    assert np.allclose(off.apply(np.ones(12), np.full(12, np.nan), [True] * 4), 1.0)
    with pytest.raises(ValueError, match="12 finite"):
        loop.apply(np.ones(12), np.full(12, np.nan), [True] * 4)
    with pytest.raises(ValueError, match="12 finite"):
        loop.apply(np.ones(12), np.zeros(11), [True] * 4)
    with pytest.raises(ValueError, match="swing"):
        TorqueLoop(1.0, -1.0)
