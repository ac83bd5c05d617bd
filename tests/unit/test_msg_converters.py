"""The message converters of /gait_state and /leg_targets, and the VMC's gait-input step:
core -> message -> core keeps every field the message carries, and the nodes and the
in-process harness share them (issue 18, item 1)."""
import dataclasses

import numpy as np
import pytest

msg = pytest.importorskip("scalf_msgs.msg", reason="scalf_msgs not built (scripts/setup.sh)")

from scalf_gait_fsm.gait_types import Gait, GaitFsmOutput, RequestedGait  # noqa: E402
from scalf_gait_fsm.gait_state_msg import fill_gait_state_msg, gait_state_from_msg  # noqa: E402
from scalf_planner.leg_targets_msg import fill_leg_targets_msg, leg_targets_from_msg  # noqa: E402
from scalf_planner.planner_core import LegPlan  # noqa: E402
from scalf_vmc.bridge import velocity_force_scale  # noqa: E402
from scalf_vmc.gait_inputs import VmcGaitInputs  # noqa: E402


def _gait_state(rng: np.random.Generator) -> GaitFsmOutput:
    r = [float(x) for x in rng.uniform(0.1, 0.9, 9)]
    return GaitFsmOutput(
        t=1.25, gait=Gait.FLYING_TROT, requested=RequestedGait.AUTO, step_frequency=r[0],
        t_stand=r[1], t_swing=r[2], t_sky=r[3], v_takeoff=r[4], v_touchdown=-r[5],
        cycle_phase=r[6], stance=(True, False, False, True), leg_phase=(0.1, 0.2, 0.3, 0.4),
        gain_ramp=(1.0, 0.0, 0.5, 0.25), transition_in_progress=True,
        transition_reason="safety: roll", cmd_vel=(r[7], -r[8], 0.3),
        clock_rate=2.5, leg_phase_rate=(1.0, 2.0, 3.0, 4.0), transition_target=Gait.TROT,
        events=("touchdown",), warnings=("w",), fallen=True, fall_reason="roll 50 deg")


def test_gait_state_round_trip_keeps_what_the_message_carries() -> None:
    gs = _gait_state(np.random.default_rng(1))
    m = fill_gait_state_msg(msg.GaitState(), gs)
    back = gait_state_from_msg(m, gs.t)
    # what the message does not carry comes back as the core's defaults
    assert back == dataclasses.replace(gs, clock_rate=None, leg_phase_rate=None,
                                       transition_target=None, events=(), warnings=())
    assert isinstance(back.gait, Gait) and isinstance(back.requested, RequestedGait)
    # every field of the message but the header was written (none left at its default)
    default = msg.GaitState()
    for name in msg.GaitState.get_fields_and_field_types():
        if name != "header":
            got, unset = getattr(m, name), getattr(default, name)
            if hasattr(got, "tolist"):   # the fixed-size arrays are numpy arrays
                got, unset = list(got), list(unset)
            assert got != unset, name


def test_a_gait_state_with_an_unknown_gait_is_refused() -> None:
    m = fill_gait_state_msg(msg.GaitState(), _gait_state(np.random.default_rng(2)))
    m.gait = 7
    with pytest.raises(ValueError, match="gait 7"):
        gait_state_from_msg(m, 0.0)


def _leg_targets(rng: np.random.Generator) -> LegPlan:
    r = [float(x) for x in rng.uniform(-1.0, 1.0, 7)]
    return LegPlan(t=0.5, swing=(False, True, True, False),
                   foot_position=rng.uniform(-0.5, 0.5, (4, 3)),
                   foot_velocity=rng.uniform(-2.0, 2.0, (4, 3)), height=0.8 + 0.1 * r[0],
                   height_rate=r[1], vx=r[2], vy=r[3], roll=r[4], pitch=r[5],
                   yaw_rate=r[6], roll_rate=0.7, pitch_rate=-0.2, terrain_pitch=0.1,
                   placement=np.ones((4, 2)))


def test_leg_targets_round_trip_keeps_what_the_message_carries() -> None:
    lt = _leg_targets(np.random.default_rng(3))
    m = fill_leg_targets_msg(msg.LegTargets(), lt)
    back = leg_targets_from_msg(m, lt.t)
    np.testing.assert_array_equal(back.foot_position, lt.foot_position)
    np.testing.assert_array_equal(back.foot_velocity, lt.foot_velocity)
    for name in ("t", "swing", "height", "height_rate", "vx", "vy", "roll", "pitch",
                 "yaw_rate"):
        assert getattr(back, name) == getattr(lt, name), name
    # not carried: the core's defaults
    assert (back.roll_rate, back.pitch_rate, back.terrain_pitch, back.placement) == (
        0.0, 0.0, 0.0, None)


def test_vmc_gait_inputs_from_the_converted_messages() -> None:
    rng = np.random.default_rng(4)
    gs, lt = _gait_state(rng), _leg_targets(rng)
    gait = gait_state_from_msg(fill_gait_state_msg(msg.GaitState(), gs), gs.t)
    targets = leg_targets_from_msg(fill_leg_targets_msg(msg.LegTargets(), lt), lt.t)
    step = VmcGaitInputs()
    stance, legs, torso = step(gait, targets)
    assert stance == (True, False, False, True)
    np.testing.assert_array_equal(legs.position, lt.foot_position)
    np.testing.assert_array_equal(legs.velocity, lt.foot_velocity)
    assert (torso.height, torso.height_rate, torso.vx, torso.vy, torso.roll, torso.pitch,
            torso.yaw_rate) == (lt.height, lt.height_rate, lt.vx, lt.vy, lt.roll, lt.pitch,
                                lt.yaw_rate)
    scale = velocity_force_scale(gs.step_frequency, gs.t_stand)
    assert scale != 1.0 and torso.velocity_force_scale == scale
    # no leg swings: no foot targets, the torso targets stay
    stance, legs, torso = step(gait, dataclasses.replace(targets, swing=(False,) * 4))
    assert legs is None and torso is not None
    # no gait state: all four in stance, unscaled; no leg targets: a stand
    stance, _, torso = step(None, targets)
    assert stance == (True,) * 4 and torso.velocity_force_scale == 1.0
    assert step(gait, None) == ((True, False, False, True), None, None)


def test_torso_state_from_the_estimate_to_each_reader() -> None:
    """The estimate filled into /torso_state reads back as the FSM's and planner's OdomState
    and as the VMC's TorsoEstimate with the same numbers (quaternion order converted)."""
    from types import SimpleNamespace

    from scalf_estimator.torso_state_msg import fill_torso_state_msg
    from scalf_gait_fsm.odom_state_msg import odom_state_from_msg
    from scalf_gait_fsm.terrain_ahead import TerrainReading
    from scalf_vmc.bridge import torso_estimate_from_msg

    rng = np.random.default_rng(5)
    q = rng.normal(size=4)
    q /= np.linalg.norm(q)
    out = SimpleNamespace(ready=True, stance=(True, False, True, False),
                          slipping=(False, False, True, False), height_above_ground=0.79,
                          terrain_pitch=0.05, position=rng.normal(size=3), quat_wxyz=q,
                          velocity_body=rng.normal(size=3),
                          angular_velocity_body=rng.normal(size=3), faults=4)
    m = fill_torso_state_msg(msg.TorsoState(), out, extra_faults=2)
    assert m.faults == 6 and list(m.orientation) == [q[1], q[2], q[3], q[0]]
    terrain = TerrainReading(inclination=0.1, ahead=0.1, feet=0.05, status="ok")
    odom = odom_state_from_msg(m, terrain, feet_body="feet")
    assert odom.position == tuple(out.position) and odom.orientation == tuple(q)
    assert odom.lin_vel == tuple(out.velocity_body)
    assert odom.ang_vel == tuple(out.angular_velocity_body)
    assert (odom.terrain_inclination, odom.terrain_ahead_known, odom.feet_body,
            odom.height_above_ground) == (0.1, True, "feet", 0.79)
    assert odom_state_from_msg(m).terrain_inclination is None
    st = torso_estimate_from_msg(m)
    np.testing.assert_array_equal(st.quat_wxyz, q)
    np.testing.assert_array_equal(st.position, out.position)
    np.testing.assert_array_equal(st.ang_vel_body, out.angular_velocity_body)
    assert (st.height, st.terrain_pitch) == (0.79, 0.05)
    # the world-frame velocity is the body velocity rotated by the attitude
    assert np.linalg.norm(st.lin_vel_world) == pytest.approx(np.linalg.norm(out.velocity_body))
