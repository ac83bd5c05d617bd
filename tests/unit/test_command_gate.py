"""The sim's checks of /joint_commands and its e-stop latch (scalf_sim.command_gate)."""

from __future__ import annotations

import numpy as np
import pytest

from scalf_description.params import JOINT_NAMES
from scalf_sim.command_gate import REJECT_KINDS, CommandGate

LIMITS = np.array([500.0, 1000.0, 1500.0] * 4)


def _gate() -> CommandGate:
    return CommandGate(LIMITS, reject_factor=2.0)


def test_a_good_command_in_any_order_maps_to_joint_order() -> None:
    gate = _gate()
    tau = np.arange(12, dtype=float) * 10.0
    order = list(reversed(range(12)))
    v = gate.check([JOINT_NAMES[i] for i in order], [tau[i] for i in order])
    assert v.tau is not None and v.kind == ""
    np.testing.assert_array_equal(v.tau, tau)
    assert sum(gate.rejected.values()) == 0


@pytest.mark.parametrize("names, effort, kind", [
    (list(JOINT_NAMES[:11]) + ["tail"], [0.0] * 12, "names"),
    (list(JOINT_NAMES[:11]), [0.0] * 11, "names"),
    (list(JOINT_NAMES), [0.0] * 11, "length"),
    (list(JOINT_NAMES), [0.0] * 5 + [float("nan")] + [0.0] * 6, "nan"),
    (list(JOINT_NAMES), [0.0] * 5 + [float("-inf")] + [0.0] * 6, "inf"),
    (list(JOINT_NAMES), [0.0] * 2 + [1e9] + [0.0] * 9, "huge"),
])
def test_bad_commands_are_rejected_with_one_line_and_counted(names, effort, kind) -> None:
    gate = _gate()
    v = gate.check(names, effort)
    assert v.tau is None and v.kind == kind
    assert v.text and "\n" not in v.text
    assert gate.rejected == {k: int(k == kind) for k in REJECT_KINDS}
    # a good command afterwards is accepted again
    assert gate.check(list(JOINT_NAMES), [1.0] * 12).tau is not None


def test_the_huge_line_names_the_joint_and_its_limit() -> None:
    v = _gate().check(list(JOINT_NAMES), [0.0] * 2 + [3001.0] + [0.0] * 9)
    assert v.kind == "huge" and JOINT_NAMES[2] in v.text and "1500 N m" in v.text


def test_efforts_up_to_the_factor_pass_for_the_actuators_to_saturate() -> None:
    tau = 2.0 * LIMITS * np.where(np.arange(12) % 2, 1.0, -1.0)
    v = _gate().check(list(JOINT_NAMES), tau.tolist())
    assert v.tau is not None
    np.testing.assert_array_equal(v.tau, tau)


def test_estop_latches_until_released_and_keeps_its_first_tick() -> None:
    gate = _gate()
    assert not gate.estop and not gate.release()
    assert gate.engage(120) and gate.estop and gate.estop_tick == 120
    assert not gate.engage(130) and gate.estop_tick == 120
    assert gate.check(list(JOINT_NAMES), [0.0] * 12).tau is not None  # checks go on
    assert gate.release() and not gate.estop and gate.estop_tick is None


@pytest.mark.parametrize("limits, factor", [(LIMITS[:11], 2.0), (LIMITS * 0.0, 2.0),
                                            (LIMITS, 0.5), (LIMITS, float("nan"))])
def test_bad_configuration_is_refused(limits, factor) -> None:
    with pytest.raises(ValueError):
        CommandGate(limits, factor)
