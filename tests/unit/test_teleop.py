"""Unit tests of the keyboard teleop logic (scalf_tools.operator.teleop_core), no ROS."""

from __future__ import annotations

import pytest

from scalf_tools.operator.teleop_core import (AUTO, FLYING_TROT, STAND, TROT, GaitView, KeyDecoder,
                                     TeleopConfig, TeleopCore, status_line)


def press(core: TeleopCore, keys: str | list[str]):
    """Feed keys; return the last action."""
    action = None
    for k in keys:
        action = core.handle(k)
    return action


def test_steps_per_axis_and_sign_conventions() -> None:
    """w/s step vx, a/d step vy (+ left), q/e step wz (+ turns left), by the configured steps."""
    core = TeleopCore(TeleopConfig(vx_step=0.1, vy_step=0.05, wz_step=0.2))
    assert press(core, "www").publish_cmd
    assert core.command == pytest.approx((0.3, 0.0, 0.0))
    press(core, "s")
    press(core, "a")
    press(core, "q")
    assert core.command == pytest.approx((0.2, 0.05, 0.2))
    press(core, "ddd")
    press(core, "ee")
    assert core.command == pytest.approx((0.2, -0.1, -0.2))


def test_arrow_keys_match_letters() -> None:
    """up/down = w/s, left/right = q/e."""
    a, b = TeleopCore(), TeleopCore()
    press(a, ["up", "up", "down", "up", "left", "left", "right"])
    press(b, "wwswqqe")
    assert a.command == b.command == pytest.approx((0.2, 0.0, 0.1))


def test_repeated_steps_return_to_exact_zero() -> None:
    """Ten up and ten down steps give exactly 0.0, not a float residue."""
    core = TeleopCore()
    press(core, "w" * 10 + "s" * 10 + "a" * 3 + "d" * 3 + "q" * 5 + "e" * 5)
    assert core.command == (0.0, 0.0, 0.0)
    assert "vx +0.00 vy +0.00 wz +0.00" in status_line(core, None, True)


def test_limits_clamp_each_axis() -> None:
    """The command never leaves [vx_min, vx_max], |vy| <= vy_max, |wz| <= wz_max."""
    cfg = TeleopConfig(vx_step=0.5, vx_max=1.2, vx_min=-0.6, vy_max=0.1, wz_max=0.25)
    core = TeleopCore(cfg)
    press(core, "w" * 10 + "a" * 10 + "q" * 10)
    assert core.command == pytest.approx((1.2, 0.1, 0.25))
    press(core, "s" * 20 + "d" * 20 + "e" * 20)
    assert core.command == pytest.approx((-0.6, -0.1, -0.25))


def test_stop_keys_zero_everything() -> None:
    """Space and k zero the whole command and ask for a publish."""
    for key in (" ", "k"):
        core = TeleopCore()
        press(core, "wwaq")
        action = core.handle(key)
        assert action.publish_cmd and action.message == "stop"
        assert core.command == (0.0, 0.0, 0.0)


def test_gait_keys_request_without_touching_the_command() -> None:
    """0..3 request stand, trot, flying trot, auto; the velocity command is unchanged."""
    core = TeleopCore()
    press(core, "ww")
    for key, gait, name in (("1", TROT, "trot"), ("2", FLYING_TROT, "flying trot"),
                            ("3", AUTO, "auto"), ("0", STAND, "stand")):
        action = core.handle(key)
        assert action.gait == gait and core.requested == gait
        assert name in action.message
        assert not action.publish_cmd
        assert core.command == pytest.approx((0.2, 0.0, 0.0))


def test_quit_sends_zero_and_unknown_keys_do_nothing() -> None:
    """Ctrl-D / Ctrl-C quit with a zero command; other keys change nothing."""
    core = TeleopCore()
    press(core, "wwq")
    for key in ("z", "Z", "esc", "\n", "9"):
        action = core.handle(key)
        assert not (action.publish_cmd or action.quit or action.gait is not None)
    assert core.command == pytest.approx((0.2, 0.0, 0.1))
    action = core.handle("\x04")
    assert action.quit and action.publish_cmd and core.command == (0.0, 0.0, 0.0)
    assert TeleopCore().handle("\x03").quit
    assert TeleopCore().handle("h").show_help and TeleopCore().handle("?").show_help


def test_decoder_arrows_split_across_reads_and_plain_escape() -> None:
    """Escape sequences become names, also when split over reads; a lone ESC is 'esc'."""
    d = KeyDecoder()
    assert d.feed("w\x1b[Aa\x1bOD") == ["w", "up", "a", "left"]
    assert d.feed("\x1b") == []
    assert d.feed("[") == []
    assert d.feed("B1") == ["down", "1"]
    assert d.feed("\x1b") == []
    assert d.flush() == ["esc"]
    assert d.feed("\x1bx") == ["esc", "x"]
    assert d.flush() == []


def test_config_rejects_nonsense() -> None:
    """Zero or negative steps and limits, or a positive vx_min, are configuration errors."""
    with pytest.raises(ValueError, match="vx_step"):
        TeleopConfig(vx_step=0.0)
    with pytest.raises(ValueError, match="wz_max"):
        TeleopConfig(wz_max=-1.0)
    with pytest.raises(ValueError, match="vx_min"):
        TeleopConfig(vx_min=0.5)


def test_status_line_shows_command_request_and_gait_state() -> None:
    """Command, request and the FSM's gait with its limited command appear; no FSM says so."""
    core = TeleopCore()
    press(core, "wwwww1")
    line = status_line(core, None, connected=False)
    assert "vx +0.50" in line and "asked trot" in line and "no gait_fsm" in line
    view = GaitView(gait=TROT, requested=TROT, cmd_vel=(0.42, 0.0, 0.0), transition=False,
                    reason="stand -> trot: requested", t=12.34)
    line = status_line(core, view, connected=True)
    assert "gait trot" in line and "limited +0.42" in line and "t=12.3s" in line
    assert "stand -> trot: requested" in line and "no gait_fsm" not in line
    view = GaitView(FLYING_TROT, AUTO, (3.0, 0.0, 0.0), True, "", 1.0)
    assert "gait flying trot (switching)" in status_line(core, view, True)


def test_estop_keys_and_fall_reset() -> None:
    core = TeleopCore()
    core.handle("w")
    a = core.handle("x")
    assert a.estop is True and a.publish_cmd and core.command == (0.0, 0.0, 0.0)
    a = core.handle("X")
    assert a.estop is False and not a.publish_cmd
    a = core.handle("r")
    assert a.reset_fall and a.estop is None and a.gait is None
    assert core.handle("w").estop is None
