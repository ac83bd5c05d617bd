"""Scenario events on a condition of the estimated pose (`when:`): the trigger logic on
synthetic series (scenario.triggers), the file format's errors, the in-process event player
(synthetic ticks and one 0.6 s run) and the ROS runner's /odom callback on constructed
Odometry messages (no graph)."""

from __future__ import annotations

import math
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from scalf_tools.operator.scenario_report import judge, verdict_line
from scalf_tools.scenario import inprocess_run
from scalf_tools.scenario.inprocess_run import EventPlayer, run_scenario_inprocess
from scalf_tools.scenario.parse import parse_scenario
from scalf_tools.scenario.triggers import Crossing, PoseTriggers, When, wrap_angle, yaw_of_quat
from scalf_tools.scenario.validate import ScenarioError

DT = 0.002


def _sc(events: list[dict[str, Any]], duration: float = 200.0, **kw: Any):
    return parse_scenario({"name": "w", "world": "flat", "duration": duration,
                           "events": events, **kw}, "w.yaml")


def _feed(trig: PoseTriggers, t: np.ndarray, x: np.ndarray, y: np.ndarray | None = None,
          yaw: np.ndarray | None = None) -> dict[int, float]:
    """Feed a series; return {index: stamp} of what fired, checking each fires once."""
    fired: dict[int, float] = {}
    zero = np.zeros_like(t)
    y = zero if y is None else y
    yaw = zero if yaw is None else yaw
    for k in range(len(t)):
        for i in trig.update(float(t[k]), float(x[k]), float(y[k]), float(yaw[k])):
            assert i not in fired, f"event {i} fired twice"
            fired[i] = float(t[k])
    return fired


# ------------------------------------------------------------------ trigger logic
def test_crossing_direction_and_after() -> None:
    """x goes 0 -> 2 -> 0 -> 2 (0.1, -0.2, 0.2 m/s): '+' fires on the way up, '-' on the way
    down, 'any' at the first crossing; `after` skips the first rise."""
    t = np.arange(0.0, 40.0, 0.01)
    x = np.interp(t, [0, 20, 30, 40], [0, 2, 0, 2])     # 1.5 at 15 (up), 22.5, 37.5 (up)
    c = [(0, When(Crossing("x", 1.5, "+"))), (1, When(Crossing("x", 1.5, "-"))),
         (2, When(Crossing("x", 1.5, "any"))), (3, When(Crossing("x", 1.5, "+"), after=20.0)),
         (4, When(Crossing("x", 1.5, "-"), after=26.0))]
    fired = _feed(PoseTriggers(c), t, x)
    assert fired[0] == pytest.approx(15.0, abs=0.011) and fired[2] == fired[0]
    assert fired[1] == pytest.approx(22.5, abs=0.011)
    assert fired[3] == pytest.approx(37.5, abs=0.011)   # the rise after 20 s, not the first
    assert 4 not in fired                               # no fall through 1.5 after 26 s
    # the first sample at or past the value: the one before is still below
    k = int(np.flatnonzero(np.isclose(t, fired[0]))[0])
    assert x[k] >= 1.5 > x[k - 1]


def test_start_of_a_circle_fires_at_the_return_not_at_the_far_side() -> None:
    """The 8's first circle (0.5 m/s forward, 0.1 lateral, 0.1 rad/s): with the reference at
    t = 0.5 and after 50 s, 'x crosses start (+)' fires where the torso is back at the start
    x moving +x (one circle, 62.83 s), not where it crosses it moving -x (half way)."""
    t = np.arange(0.0, 80.0, DT)
    w, v = 0.1, complex(0.5, 0.1)
    s = np.clip(t - 0.5, 0.0, None)                    # standing until the command
    p = v * (np.exp(1j * w * s) - 1.0) / (1j * w) + complex(3.0, -2.0)   # starts at (3, -2)
    trig = PoseTriggers([(0, When(Crossing("x", None, "+"), after=50.0, ref_t=0.5)),
                         (1, When(Crossing("x", None, "-"), after=1.0, ref_t=0.5))])
    fired = _feed(trig, t, p.real, p.imag)
    assert fired[0] == pytest.approx(0.5 + 2 * math.pi / w, abs=0.01)
    k = int(round(fired[0] / DT))
    assert p.imag[k] == pytest.approx(-2.0, abs=0.01)       # back at the start
    half = 0.5 + (math.pi - 2 * math.atan(0.2)) / w         # the far crossing, moving -x
    assert fired[1] == pytest.approx(half, abs=0.01)


def test_yaw_is_unwrapped_for_one_full_turn() -> None:
    """The estimate's yaw wraps at +-pi; 'yaw_turned' 6.283 fires after one full turn at
    0.1 rad/s from the reference, 'yaw' 4.0 (unwrapped from the first sample) at 40 s; the
    wrapped yaw alone never reaches 4.0."""
    t = np.arange(0.0, 80.0, 0.01)
    yaw = np.array([wrap_angle(a) for a in 0.1 * t])
    assert yaw.max() < math.pi
    trig = PoseTriggers([(0, When(Crossing("yaw_turned", 6.283, "+"), ref_t=5.0)),
                         (1, When(Crossing("yaw", 4.0, "+"))),
                         (2, When(Crossing("yaw", None, "-"), ref_t=5.0))])
    fired = _feed(trig, t, np.zeros_like(t), yaw=yaw)
    assert fired[0] == pytest.approx(5.0 + 62.83, abs=0.011)
    assert fired[1] == pytest.approx(40.0, abs=0.011)
    assert 2 not in fired and trig.pending() == [2]      # it only turned one way


def test_never_fires_repeated_stamps_and_a_reference_event() -> None:
    """A condition that is not met stays pending; a re-sent sample (same stamp) is ignored
    (it would make a false crossing here); a reference event's own fire sample is the
    reference pose of the condition that names it."""
    trig = PoseTriggers([(0, When(Crossing("x", 1.0, "+"))),
                         (1, When(Crossing("x", 9.0, "+"))),
                         (2, When(Crossing("y", None, "+"), ref_event=0))])
    assert trig.update(0.0, 0.0, 0.5, 0.0) == []
    assert trig.update(0.1, 1.0, 0.5, 0.0) == [0]        # x reached 1.0: fired, y ref 0.5
    assert trig.update(0.1, 1.0, 0.0, 0.0) == []         # older/same stamp: ignored
    assert trig.update(0.2, 1.0, 0.4, 0.0) == []
    assert trig.update(0.3, 1.0, 0.6, 0.0) == [2]        # y back up through 0.5
    assert trig.update(0.4, 0.0, 0.0, 0.0) == []
    assert trig.update(0.5, 2.0, 0.0, 0.0) == []         # 0 crosses 1.0 again: fired once
    assert trig.pending() == [1] and trig.fired == {0: 0.1, 2: 0.3}


def test_yaw_of_quat() -> None:
    for a in (0.0, 1.0, -2.5, 3.1):
        assert yaw_of_quat(math.cos(a / 2), 0.0, 0.0, math.sin(a / 2)) == pytest.approx(a)


# ------------------------------------------------------------------ file format
def test_a_when_event_parses_with_its_default_reference() -> None:
    sc = _sc([{"t": 0.5, "cmd_vel": {"vx": 0.5}},
              {"when": {"after": 50.0, "crosses": {"axis": "x", "value": "start",
                                                   "direction": "+"}},
               "cmd_vel": {"vx": 0.5, "vy": -0.1}, "label": "reverse"},
              {"when": {"after": 60, "crosses": {"axis": "yaw_turned", "value": 6.283}},
               "gait": "stand", "optional": True},
              {"t": 70.0, "gait": "trot"}])
    e = sc.events[1]
    assert e.t is None and e.at == 50.0 and e.action == "cmd_vel"
    assert e.when == When(Crossing("x", None, "+"), after=50.0, ref_t=0.5)
    assert sc.events[2].optional and sc.events[2].when.ref_t == 0.5
    assert sc.first_event("cmd_vel").t == 0.5
    ran = sc.resolved({1: 63.4})                         # 2 never fired: left out
    assert [(e.t, e.action) for e in ran.events] == [(0.5, "cmd_vel"), (63.4, "cmd_vel"),
                                                     (70.0, "gait")]
    assert sc.unfired([2])[0]["optional"] is True
    # the first cmd_vel event is a when event: the reference is the sample it fired at
    sc = _sc([{"when": {"after": 1.0, "crosses": {"axis": "y", "value": 0.1}},
               "cmd_vel": {"vx": 0.5}},
              {"when": {"after": 5.0, "crosses": {"axis": "x", "value": "start"}},
               "gait": "stand"}])
    assert sc.events[1].when.ref_event == 0 and sc.events[1].when.ref_t is None
    assert sc.resolved({0: 2.0}).first_event("cmd_vel").t == 2.0


W = {"after": 5.0, "crosses": {"axis": "x", "value": "start", "direction": "+"}}
CMD = {"t": 0.5, "cmd_vel": {"vx": 0.5}}


@pytest.mark.parametrize("events, match", [
    ([CMD, {"t": 6.0, "when": W, "gait": "stand"}], r"'events\[1\].when': give either t or"),
    ([CMD, {"when": dict(W, crosses={"axis": "z", "value": 1}), "gait": "stand"}],
     r"'events\[1\].when.crosses.axis' must be one of x, y, yaw, yaw_turned"),
    ([CMD, {"when": dict(W, crosses={"axis": "x", "value": 1, "direction": "up"}),
            "gait": "stand"}], r"'events\[1\].when.crosses.direction' must be one of"),
    ([CMD, {"when": dict(W, crosses={"axis": "x", "value": "begin"}), "gait": "stand"}],
     r"'events\[1\].when.crosses.value' must be a number or start"),
    ([CMD, {"when": dict(W, crosses={"axis": "x"}), "gait": "stand"}],
     r"'events\[1\].when.crosses.value' is missing"),
    ([CMD, {"when": {"after": 5.0}, "gait": "stand"}], r"'events\[1\].when.crosses' is missing"),
    ([CMD, {"when": dict(W, at=3), "gait": "stand"}], r"'events\[1\].when.at': unknown key"),
    ([CMD, {"when": dict(W, after=300), "gait": "stand"}],
     r"'events\[1\].when.after' = 300 is not before duration"),
    ([CMD, {"when": dict(W, crosses={"axis": "yaw_turned", "value": "start"}),
            "gait": "stand"}], r"'events\[1\].when.crosses.value': yaw_turned is the turn"),
    ([CMD, {"when": W, "push": {"force": [1, 0, 0]}}],
     r"'events\[1\].push': a when event can be gait, cmd_vel, release_pendulum"),
    ([CMD, {"t": 1.0, "gait": "stand", "optional": True}],
     r"'events\[1\].optional': only a when event is optional"),
    ([CMD, {"when": W, "gait": "stand", "optional": "yes"}],
     r"'events\[1\].optional' must be true or false"),
    ([{"when": W, "gait": "stand"}], r"'events\[0\].when.ref_t' is needed: there is no cmd_vel"),
    ([{"when": W, "cmd_vel": {"vx": 1}}],
     r"'events\[0\].when.ref_t' is needed: the first cmd_vel event is this one"),
    ([CMD, {"when": W, "gait": "stand"}, {"t": 2.0, "gait": "trot"}],
     r"'events\[2\].t': events must be in time order"),
    ([{"t": 6.0, "gait": "trot"}, CMD], r"'events\[1\].t': events must be in time order"),
    ([CMD, {"t": 6.0, "gait": "trot"}, {"when": W, "gait": "stand"}],
     r"'events\[2\].when.after': events must be in time order"),
    ([{"gait": "trot"}], r"'events\[0\].t' is missing \(sim time of the event \[s\], or a when"),
])
def test_a_bad_when_names_the_key(events: list, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        _sc(events, duration=100.0)


def test_a_bad_when_file_exits_2_in_one_line(tmp_path, capsys) -> None:
    f = tmp_path / "b.yaml"
    f.write_text("name: b\nworld: flat\nduration: 5.0\nevents:\n"
                 "  - {t: 0.5, cmd_vel: {vx: 0.5}}\n"
                 "  - {when: {after: 1.0, crosses: {axis: x, value: start, direction: +x}},"
                 " gait: stand}\n", encoding="utf-8")
    assert inprocess_run.main([str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "'events[1].when.crosses.direction' must be one of" in err[0]


# ------------------------------------------------------------------ in-process player
class _FakeHarness:
    dt = 0.002

    def __init__(self) -> None:
        self.request, self.cmd_vel = "stand", (0.0, 0.0, 0.0)


def _log(t: float, est_y: float, gt_y: float, ready: bool = True) -> Any:
    return SimpleNamespace(t=t, est_position=np.array([0.0, est_y, 0.8]),
                           gt_position=np.array([0.0, gt_y, 0.8]),
                           est_quat=np.array([1.0, 0.0, 0.0, 0.0]), est_ready=ready)


def test_the_player_fires_on_the_estimate_and_acts_from_the_next_tick() -> None:
    """Synthetic ticks where the estimate lags the truth by 5 ticks: the event fires after
    the tick whose ESTIMATE crossed (the truth crossed 5 ticks earlier), and the command is
    set for the next tick; samples from before the estimator was ready (no /odom) are not
    fed."""
    sc = _sc([{"t": 0.01, "cmd_vel": {"vx": 0.3}},
              {"when": {"after": 0.02, "crosses": {"axis": "y", "value": 0.05}},
               "cmd_vel": {"vx": 0.0, "vy": 0.2}, "label": "sideways"}], duration=1.0)
    h = _FakeHarness()
    setup = SimpleNamespace(push_limits=(1e4, 1e4, 8), push_duration=0.2)
    player = EventPlayer(sc, h, setup)
    y = 0.001 * np.arange(100)                          # +0.001 m per tick
    cmds = []
    for k in range(100):
        player.before_tick(k * 2_000_000)
        cmds.append(h.cmd_vel)
        # the estimate reads 5 ticks behind the truth; before it is ready (tick < 15) a
        # jump to 0.9 after `after` (tick 13) that would fire the event if it were fed
        est = y[k - 5] if k >= 15 else (0.9 if k == 13 else 0.0)
        player.after_tick(_log(k * h.dt, est, y[k], ready=k >= 15))
    fired = [e for e in player.applied if "fired_at" in e]
    assert len(fired) == 1 and fired[0]["index"] == 1
    assert fired[0]["fired_at"] == pytest.approx(55 * h.dt)      # est y = 0.050 at tick 55
    assert fired[0]["applied_at"] == pytest.approx(56 * h.dt)
    assert cmds[55] == (0.3, 0.0, 0.0) and cmds[56] == (0.0, 0.2, 0.0)
    assert cmds[4] == (0.0, 0.0, 0.0) and cmds[5] == (0.3, 0.0, 0.0)   # the timed one
    assert player.unfired() == []


def test_a_short_run_fires_a_when_event_at_the_tick_its_estimate_crossed(monkeypatch) -> None:
    """0.6 s in the harness: a 3000 N push in +y at 0.3 s; 'y crosses 0.02 (+)' on the
    estimate requests trot; the FSM gets the request from the next tick on. A condition that
    never fires is reported; optional, it does not fail the run; required, it does."""
    calls: list[tuple[float, Any]] = []
    real = inprocess_run.build_harness

    def build(setup: Any) -> Any:
        h = real(setup)
        step = h.fsm.step

        def spy(t, dt, contacts, request, cmd, odom):  # noqa: ANN001 - GaitFsm.step's
            calls.append((t, request))
            return step(t, dt, contacts, request, cmd, odom)
        h.fsm.step = spy
        return h
    monkeypatch.setattr(inprocess_run, "build_harness", build)
    sc = _sc([{"t": 0.3, "push": {"force": [0.0, 3000.0, 0.0]}},
              {"when": {"after": 0.3, "crosses": {"axis": "y", "value": 0.02}},
               "gait": "trot", "label": "trot once pushed"},
              {"when": {"after": 0.3, "crosses": {"axis": "x", "value": 5.0}},
               "gait": "stand", "optional": True, "label": "never"}], duration=0.6)
    r = run_scenario_inprocess(sc, keep_logs=True)
    t = np.array([lg.t for lg in r.logs])
    est_y = np.array([lg.est_position[1] for lg in r.logs])
    k = int(np.flatnonzero((t >= 0.3) & (est_y >= 0.02))[0])
    assert est_y[k - 1] < 0.02 and 0.31 < t[k] < 0.45              # the push moved it
    ev = [e for e in r.run["events"] if e.get("index") == 1]
    assert len(ev) == 1 and ev[0]["fired_at"] == pytest.approx(t[k])
    assert ev[0]["applied_at"] == pytest.approx(t[k + 1])
    trot = [c[0] for c in calls if c[1] == "trot"]
    assert trot and trot[0] == pytest.approx(t[k + 1], abs=1e-9)
    # the FSM gets each request once (the first call: the initial stand)
    assert calls[0][1] == "stand" and len(trot) == 1
    assert all(c[1] is None for c in calls[1:] if c[0] < t[k + 1] - 1e-9)
    assert [u["index"] for u in r.run["unfired_events"]] == [2]
    assert r.judged["passed"] is True, r.judged                    # optional: still healthy
    required = [dict(u, optional=False) for u in r.run["unfired_events"]]
    j = judge(sc, r.metrics, r.checks, "", required)
    assert j["passed"] is False and j["health"]["passed"] is False
    code, line = verdict_line(sc, r.checks, j["passed"], "", required)
    assert code == 1 and "events[2] 'never' never fired (x crosses 5 (+) after 0.3 s)" in line


# ------------------------------------------------------------------ ROS runner callback
def _odom(t: float, x: float, y: float, yaw: float) -> Any:
    from nav_msgs.msg import Odometry

    m = Odometry()
    ns = int(round(t * 1e9))
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(ns, 1_000_000_000)
    m.pose.pose.position.x, m.pose.pose.position.y = x, y
    m.pose.pose.orientation.w, m.pose.pose.orientation.z = math.cos(yaw / 2), math.sin(yaw / 2)
    return m


def test_the_operator_fires_on_odom_messages() -> None:
    """PoseWatch (the runner's /odom callback) on constructed Odometry messages: the event
    is published at the first message meeting the condition, once, with the message's
    stamp and the /clock time it was published at; a re-sent message changes nothing."""
    pytest.importorskip("nav_msgs.msg")
    from scalf_tools.operator.ros_operator import PoseWatch, odom_sample

    sc = _sc([{"t": 0.5, "cmd_vel": {"vx": 0.5}},
              {"when": {"after": 1.0, "crosses": {"axis": "x", "value": "start"}},
               "cmd_vel": {"vx": 0.5, "vy": -0.1, "wz": -0.1}, "label": "reverse"},
              {"when": {"after": 1.0, "crosses": {"axis": "yaw_turned", "value": 3.0}},
               "gait": "stand", "label": "half turn"}], duration=10.0)
    published: list[tuple[str, Any, float]] = []
    clock = {"t": 0.0}
    watch = PoseWatch(sc, lambda e, t: published.append((e.action, e.value, t)),
                      lambda: clock["t"])
    assert odom_sample(_odom(1.25, 2.0, -1.0, 2.0)) == pytest.approx((1.25, 2.0, -1.0, 2.0))
    # x: 1.0 at the reference (0.5 s), dips to 0.8, back up through 1.0 at 1.5 s
    for t, x, yaw in ((0.4, 0.9, 0.0), (0.5, 1.0, 0.1), (1.0, 0.8, 1.0), (1.2, 0.9, 2.0),
                      (1.2, 1.5, 2.0), (1.5, 1.05, 2.9), (1.6, 1.2, 3.2), (1.8, 0.5, 3.4)):
        clock["t"] = t + 0.004                          # /clock a little ahead of /odom
        watch.on_odom(_odom(t, x, 0.0, wrap_angle(yaw)))
    assert published == [("cmd_vel", (0.5, -0.1, -0.1), 1.5), ("gait", "stand", 1.6)]
    assert [(f["index"], f["fired_at"], f["published_at"]) for f in watch.fired] == \
        [(1, 1.5, pytest.approx(1.504)), (2, 1.6, pytest.approx(1.604))]
    assert watch.unfired() == []


def test_operator_apply_publishes_each_action() -> None:
    """Operator.apply: the event's action to the right publisher method (stand-in node)."""
    from scalf_tools.operator.ros_operator import Operator

    sc = _sc([{"t": 0.5, "gait": "trot"}, {"t": 1.0, "cmd_vel": {"vx": 0.4}},
              {"t": 2.0, "push": {"force": [1.0, 0.0, 0.0]}}], duration=5.0)
    calls: list[tuple] = []
    stub = SimpleNamespace(gait=lambda g, t: calls.append(("gait", g, t)),
                           cmd=lambda v: calls.append(("cmd", v)),
                           release_pendulum=lambda: calls.append(("release",)))
    Operator.apply(stub, sc.events[0], 0.5)
    Operator.apply(stub, sc.events[1], 1.0)
    assert calls == [("gait", "trot", 0.5), ("cmd", (0.4, 0.0, 0.0))]
    with pytest.raises(ValueError, match="published before the run"):
        Operator.apply(stub, sc.events[2], 2.0)
