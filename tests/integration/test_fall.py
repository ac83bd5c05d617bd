"""Fall handling over ROS (issue 20): a push knocks the trotting robot over; the gait FSM
detects it from the estimate, latches it (gait STAND, /gait_state `fallen`), ignores gait
requests, the VMC crouches and damps, the bag records it and the scenario metric counts it,
and /gait_fsm/reset_fall clears it (the VMC then starts its stand-up); a robot still on its
back is detected again."""

from __future__ import annotations

import re
import signal

import numpy as np
from geometry_msgs.msg import WrenchStamped
from std_srvs.srv import Trigger

from graph_helpers import QOS, Operator, ns_of, start_graph, trot
from harness import wait_for
from scalf_gait_fsm.gait_types import quat_to_rpy
from scalf_msgs.msg import GaitRequest, GaitState, TorsoState
from scalf_tools.bag import open_bag
from scalf_tools.evaluation.metrics import metric_falls_detected
from scalf_tools.evaluation.run_data import load_run


def _child(graph, name: str):
    return next(c for c in graph.children if c.name == name)


def test_a_fall_is_detected_latched_damped_recorded_and_reset(graph, probe, tmp_path) -> None:
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS)
    probe.subscribe("/torso_state", TorsoState, QOS)
    rec = graph.start("scalf_tools", "record", params={
        "output": str(tmp_path / "bag"), "flush_period": 0.2,
        "regex": "^/(clock|gait_state|ground_truth/odom)$"})
    wait_for(lambda: "recording to" in rec.log(), 30.0, "the recorder")
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    t_push = trot(op, probe, 0.5) + 1.0
    op.wait_until(t_push - 0.5)
    fsm, vmc = _child(graph, "gait_fsm"), _child(graph, "vmc")
    assert "FALL" not in fsm.log(), "no fall before the push"
    push = WrenchStamped()
    push.header.stamp.sec, push.header.stamp.nanosec = int(t_push), int(t_push % 1 * 1e9)
    push.wrench.force.y, push.wrench.torque.x = 15000.0, 4000.0
    pub = probe.node.create_publisher(WrenchStamped, "/disturbance", QOS)
    wait_for(lambda: pub.get_subscription_count() > 0, 30.0, "the sim's /disturbance")
    pub.publish(push)
    wait_for(lambda: "FALL detected" in fsm.log(), 120.0, "the FSM to detect the fall")
    m = re.search(r"FALL detected at t = (\d+\.\d+) s: (.*); standing", fsm.log())
    assert m, fsm.log()[-2000:]
    t_fall, why = float(m.group(1)), m.group(2)
    print(f"pushed at {t_push:.2f} s; FSM: fall at {t_fall:.3f} s: {why}")
    assert t_push < t_fall < t_push + 3.0
    w = op.window(t_push - 0.1, t_fall)
    tilt = np.degrees(np.abs(w["rpy"][:, :2]).max())
    print(f"ground truth by then: max tilt {tilt:.0f} deg, lowest z {w['pos'][:, 2].min():.2f} m")
    assert tilt > 40.0 or w["pos"][:, 2].min() < 0.5, "the robot really fell (ground truth)"
    wait_for(lambda: "reports a fall" in vmc.log(), 30.0, "the VMC's fall behaviour")
    assert f"/gait_state reports a fall ({why})" in vmc.log()
    op.wait_until(t_fall + 1.0)
    after = [g for g in probe.snapshot("/gait_state") if ns_of(g) > (t_fall + 0.01) * 1e9]
    assert after and all(g.fallen and g.gait == GaitState.STAND and g.fall_reason == why
                         for g in after)
    op.gait(GaitRequest.TROT)  # ignored while latched
    wait_for(lambda: "ignored: a fall is latched" in fsm.log(), 30.0, "the refusal")
    op.wait_until(op.clock() + 0.5)
    assert probe.last("/gait_state").gait == GaitState.STAND
    client = probe.node.create_client(Trigger, "/gait_fsm/reset_fall")
    wait_for(client.service_is_ready, 30.0, "the reset service")
    t_reset = op.clock()
    fut = client.call_async(Trigger.Request())
    wait_for(fut.done, 30.0, "the reset answer")
    assert fut.result().success and "fall reset by the operator" in fut.result().message
    wait_for(lambda: "the fall was reset at t = " in vmc.log(), 30.0, "the VMC stand-up")
    # The robot still lies on its back: the reset clears the latch, and the monitor latches
    # again after fall_confirm_time.
    wait_for(lambda: fsm.log().count("FALL detected") == 2, 60.0, "the fall detected again")

    def states() -> list[tuple[float, bool]]:
        return [(ns_of(g) * 1e-9, g.fallen) for g in probe.snapshot("/gait_state")
                if ns_of(g) > (t_fall + 0.01) * 1e9]

    def relatched() -> bool:  # the probe sees the cleared ticks and the new latch
        cleared = [t for t, f in states() if not f]
        return bool(cleared) and any(f and t > cleared[0] for t, f in states())
    wait_for(relatched, 60.0, "the probe to see fallen cleared and latched again")
    cleared = [t for t, f in states() if not f]
    refell = min(t for t, f in states() if f and t > cleared[0])
    print(f"reset requested at about {t_reset:.2f} s; cleared {cleared[0]:.3f}-"
          f"{cleared[-1]:.3f} s; latched again at {refell:.3f} s")
    # The estimate's tilt, tick by tick: the new latch comes fall_confirm_time (0.1 s) after
    # the tilt went over fall_max_tilt (0.9 rad) for good. The robot may rock under the limit
    # after the reset (the reset's tick is wall-timed), so that onset is found, not assumed.
    over = sorted((ns_of(m) * 1e-9, max(abs(v) for v in quat_to_rpy(
        (m.orientation[3], *m.orientation[:3]))[:2]) > 0.9)
        for m in probe.snapshot("/torso_state") if m.ready
        and cleared[0] - 1e-6 <= ns_of(m) * 1e-9 <= refell + 1e-6)
    t_on = refell
    for t, o in reversed(over):
        if not o:
            break
        t_on = t
    print(f"  the estimate's tilt over the limit from {t_on:.3f} s ({len(over)} ticks seen)")
    assert over and over[-1][0] >= refell - 1e-6, "the probe has the estimate up to the latch"
    assert abs(refell - t_on - 0.1) <= 0.006, "latched again fall_confirm_time after the onset"
    graph.stop_child(rec, signal.SIGINT, timeout=20.0)
    assert rec.proc.returncode == 0, rec.log()[-3000:]
    with open_bag(tmp_path / "bag") as bag:
        detected, _ = metric_falls_detected(load_run(bag))
    print(f"bag: falls detected {detected}")
    assert detected["count"] == 2 and detected["events"][0]["reason"] == why
    assert abs(detected["events"][0]["t"] - t_fall) < 0.01
    assert abs(detected["events"][1]["t"] - refell) < 0.01 and "tilt" in \
        detected["events"][1]["reason"]
    graph.assert_running()
