"""scalf_tools.bag.recorder_status: the recorder's state of each topic, as tools wait on it."""

from __future__ import annotations

import pytest

from scalf_tools.bag.recorder_status import STATES, missing, reached, state_of


def test_states_in_order() -> None:
    assert state_of(False, False) == "subscribed"
    assert state_of(True, False) == "matched"
    assert state_of(True, True) == "receiving"
    assert STATES == ("subscribed", "matched", "receiving")


def test_a_later_state_satisfies_an_earlier_one_and_a_prefix_is_not_a_topic() -> None:
    states = {"/tf_static": "receiving", "/cmd_vel": "subscribed", "/imu": "matched"}
    assert reached(states, {"/tf_static": "matched", "/cmd_vel": "subscribed"})
    assert not reached(states, {"/tf": "matched"})            # only /tf_static is there
    assert not reached(states, {"/imu": "receiving"})
    assert reached(states, {})
    assert missing(states, {"/tf": "matched", "/imu": "receiving", "/cmd_vel": "subscribed"}) \
        == ["/tf (not subscribed, want matched)", "/imu (matched, want receiving)"]


def test_an_unknown_state_is_an_error() -> None:
    with pytest.raises(ValueError, match="unknown recorder state 'flowing'"):
        reached({}, {"/imu": "flowing"})
