"""Robustness over ROS (issue 11): bad input, bad configuration, dying nodes, sensor faults,
load and exposure. Every fault of docs/robustness.md has its test here.

Each full-graph test is kept short in sim time (the graph runs at ~0.4x real time on 2
cores); children are started with `ros2 run` on the test's own ROS_DOMAIN_ID (harness.py),
and the graph fixture fails a test whose node crashed or printed a traceback.
"""

from __future__ import annotations

import math
import os
import re
import signal
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import Twist, WrenchStamped
from sensor_msgs.msg import Imu
from std_srvs.srv import Trigger

from graph_helpers import (
    NODES, QOS, Operator, ns_of, start_graph, trot, wait_for_gait_nodes)
from harness import ROOT, wait_for
from scalf_msgs.msg import (
    FootContacts, ForceDistribution, GaitRequest, GaitState, LegTargets, TorsoState)
from scalf_tools.bag import RosbagsBag, open_bag

TROT_LIMITS = (-0.8, 2.6, 0.3, 0.5)  # gait_fsm.yaml trot (vx_min, vx_max, vy_max, wz_max)
# [s] how far the probe's /clock may trail the sim's newest tick (10 ticks at 500 Hz)
KILL_CLOCK_SLACK = 0.02


def _count(child, pattern: str) -> int:
    """Lines of the child's log matching the regex `pattern`."""
    return len(re.findall(pattern, child.log()))


def _stale_outstanding(vmc) -> list[str]:
    """The gait inputs the VMC has said are stale and not yet said are current again."""
    return [t for t in ("/gait_state", "/leg_targets")
            if _count(vmc, rf"{t} is stale") > _count(vmc, rf"{t} is current again")]


def _child(graph, name: str):
    return next(c for c in graph.children if c.name == name)


def _assert_up(op: Operator, t0: float, t1: float, max_tilt_deg: float = 10.0) -> None:
    """Torso above 0.6 m and roll/pitch within `max_tilt_deg` between sim times t0, t1."""
    w = op.window(t0, t1)
    assert len(w["t"]) > 0.9 * (t1 - t0) * 500, "ground truth of every tick"
    z_min = float(w["pos"][:, 2].min())
    tilt = float(np.degrees(np.abs(w["rpy"][:, :2])).max())
    print(f"  [{t0:.1f}, {t1:.1f}] s: min z {z_min:.3f} m, max |roll|,|pitch| {tilt:.1f} deg")
    assert z_min > 0.6, f"the torso sank to {z_min:.3f} m"
    assert tilt < max_tilt_deg, f"the torso tilted {tilt:.1f} deg"


def _twist(vx: float, vy: float, wz: float) -> Twist:
    m = Twist()
    m.linear.x, m.linear.y, m.angular.z = vx, vy, wz
    return m


def test_bad_commands_are_rejected_once_and_the_trot_goes_on(graph, probe) -> None:
    """/cmd_vel NaN, inf and 100x the limits, an unknown /gait_request, NaN and oversized
    /disturbance (force and torque): one warning per kind (each sent twice), the trot goes
    on, the robot stays up, the limited command stays within the trot limits."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS)
    start_graph(graph, probe)
    dist = probe.node.create_publisher(WrenchStamped, "/disturbance", QOS)
    op.wait_until(0.3, 90.0)
    t0 = trot(op, probe)
    fsm, sim = _child(graph, "gait_fsm"), _child(graph, "sim")
    nan, inf = math.nan, math.inf
    for _ in range(2):
        op.cmd_pub.publish(_twist(nan, 0.0, 0.0))
        op.cmd_pub.publish(_twist(0.0, -inf, 0.0))
        bad = GaitRequest()
        bad.gait = 7
        op.gait_pub.publish(bad)
        w = WrenchStamped()
        w.wrench.force.y = nan
        dist.publish(w)
        w = WrenchStamped()
        w.wrench.force.x = 1.0e6
        dist.publish(w)
        w = WrenchStamped()
        w.wrench.torque.z = 1.0e6
        dist.publish(w)
    expected = [
        (fsm, r"\[WARN\].*/cmd_vel .*NaN rejected"), (fsm, r"\[WARN\].*/cmd_vel .*inf rejected"),
        (fsm, r"\[WARN\].*/gait_request with unknown gait 7 rejected"),
        (sim, r"\[WARN\].*/disturbance with NaN/inf rejected"),
        (sim, r"\[WARN\].*/disturbance of 1000000 N exceeds disturbance_max_force"),
        (sim, r"\[WARN\].*/disturbance of 1000000 N m exceeds disturbance_max_torque")]
    wait_for(lambda: all(_count(c, p) for c, p in expected), 30.0,
             "a warning for every bad message")
    t_big = op.clock()
    for _ in range(2):
        op.cmd(2.6 * 100, 0.3 * 100, 0.5 * 100)
    wait_for(lambda: _count(fsm, r"\[WARN\].*/cmd_vel .* beyond every gait's limits"), 30.0,
             "the limit warning")
    op.wait_until(t_big + 1.0)
    op.cmd(0.0)
    t_end = op.clock() + 1.5
    op.wait_until(t_end)
    graph.assert_running()
    for child, p in expected:
        assert _count(child, p) == 1, f"{child.name}: '{p}' logged once"
    assert _count(fsm, r"beyond every gait's limits") == 1
    states = [m for m in probe.snapshot("/gait_state") if ns_of(m) >= t0 * 1e9]
    assert all(m.gait == GaitState.TROT for m in states), "the trot went on"
    lo, hi, vy_max, wz_max = TROT_LIMITS
    cmds = np.array([(m.cmd_vel.linear.x, m.cmd_vel.linear.y, m.cmd_vel.angular.z)
                     for m in states])
    assert np.isfinite(cmds).all()
    assert (cmds[:, 0] >= lo).all() and (cmds[:, 0] <= hi).all()
    assert (np.abs(cmds[:, 1]) <= vy_max + 1e-9).all()
    assert (np.abs(cmds[:, 2]) <= wz_max + 1e-9).all()
    big = [m for m in states if t_big * 1e9 < ns_of(m) <= (t_big + 1.0) * 1e9]
    assert max(m.cmd_vel.linear.x for m in big) > 0.5, "the clamped command was followed"
    print(f"bad commands: limited command max vx {cmds[:, 0].max():.2f} m/s, "
          f"|vy| {np.abs(cmds[:, 1]).max():.2f}, |wz| {np.abs(cmds[:, 2]).max():.2f}")
    _assert_up(op, t0, t_end)


ROBOT_YAML = ROOT / "src" / "scalf_description" / "config" / "robot.yaml"
# (package, executable, ros args, file to write, what the one line must name)
BAD_CONFIG = {
    "missing_params_file": ("scalf_sim", "sim", ["--params-file", "{tmp}/nope.yaml"], None,
                            r"parameter file '{tmp}/nope.yaml': No such file"),
    "malformed_params_file": ("scalf_vmc", "vmc", ["--params-file", "{tmp}/bad.yaml"],
                              ("bad.yaml", "/**:\n  ros__parameters:\n    input_wait: [0.2\n"),
                              r"parameter file '{tmp}/bad.yaml': not valid YAML"),
    "out_of_range": ("scalf_estimator", "estimator", ["-p", "trust_force_low:=-5.0"], None,
                     r"parameter 'trust_force_low' .*allowed range"),
    "wrong_type": ("scalf_sim", "sim", ["-p", "control_rate:=fast"], None,
                   r"parameter 'control_rate' .*\(expected float.*expecting type 'DOUBLE'"),
    "invalid_value": ("scalf_gait_fsm", "gait_fsm", ["-p", "trot_step_frequency:=0.0"], None,
                      r"trot_step_frequency must be > 0"),
    "missing_mjcf": ("scalf_sim", "sim", ["-p", "model_file:={tmp}/scene.xml"], None,
                     r"MJCF file '{tmp}/scene.xml': MJCF file not found"),
    "broken_mjcf": ("scalf_sim", "sim", ["-p", "model_file:={tmp}/broken.xml"],
                    ("broken.xml", "<mujoco><worldbody>\n"),
                    r"MJCF file '{tmp}/broken.xml': XML parse error"),
    "unknown_world": ("scalf_sim", "sim", ["-p", "world:=moon"], None,
                      r"world 'moon': unknown world 'moon'; known worlds: flat"),
    "missing_robot_file": ("scalf_planner", "planner",
                           ["-p", "robot_params_file:={tmp}/robot.yaml"], None,
                           r"robot parameter file '{tmp}/robot.yaml': .*not found"),
    "robot_value_out_of_range": (
        "scalf_vmc", "vmc", ["-p", "robot_params_file:={tmp}/robot.yaml"],
        ("robot.yaml", ROBOT_YAML.read_text().replace("mass: 244.0", "mass: -244.0", 1)),
        r"robot parameter file '{tmp}/robot.yaml': .*robot\.torso.*must be > 0"),
}


@pytest.mark.parametrize("case", list(BAD_CONFIG))
def test_bad_configuration_exits_2_with_one_line(graph, tmp_path: Path, case: str) -> None:
    """A bad parameter file, value, MJCF or world: the node exits 2 at start-up with one line
    that names the file or parameter, no traceback."""
    pkg, exe, args, file, pattern = BAD_CONFIG[case]
    tmp = str(tmp_path)
    if file is not None:
        (tmp_path / file[0]).write_text(file[1])
    res = graph.run(["ros2", "run", pkg, exe, "--ros-args",
                     *(a.format(tmp=tmp) for a in args)], timeout=90.0)
    lines = [x for x in (res.stdout + res.stderr).splitlines() if x.strip()]
    print(f"{case}: exit {res.returncode}: {lines}")
    assert res.returncode == 2
    assert len(lines) == 1 and lines[0].startswith("[FATAL] "), "one line"
    assert re.search(pattern.format(tmp=re.escape(tmp)), lines[0]), pattern

def _kill(child) -> None:
    """SIGKILL a child's process group (a crash the test causes, not one it reports)."""
    child.stopped_by_us = True
    os.killpg(child.proc.pid, signal.SIGKILL)
    child.proc.wait(timeout=10.0)


def test_vmc_sigkill_damps_records_and_restarts_to_a_stand(graph, probe, tmp_path) -> None:
    """SIGKILL of the VMC during trot: the sim damps within its command timeout, says why
    and keeps publishing; the robot collapses and the FSM latches that as a fall (height);
    the recorder keeps recording and its bag reads; a restarted VMC crouches while the fall
    is latched, and after the operator's reset stands the collapsed robot up and holds a
    four-foot stand (the FSM stands after a fall)."""
    op = Operator(probe)
    probe.subscribe("/foot_contacts", FootContacts, QOS, keep=50)
    probe.subscribe("/force_distribution", ForceDistribution, QOS, keep=50)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    rec = graph.start("scalf_tools", "record", params={
        "output": str(tmp_path / "bag"), "flush_period": 0.2,
        "regex": "^/(clock|joint_commands|ground_truth/odom|gait_state)$"})
    wait_for(lambda: "recording to" in rec.log(), 30.0, "the recorder")
    start_graph(graph, probe, {"command_timeout": 0.5})
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe) + 1.0)
    sim = _child(graph, "sim")
    t_kill = op.clock()
    wall_kill = time.time()  # the clock of the nodes' log stamps
    _kill(_child(graph, "vmc"))
    wait_for(lambda: "applying joint damping" in sim.log(), 10.0, "the sim to damp")
    fsm = _child(graph, "gait_fsm")
    # When the sim damped, by its own log stamp: the test's polling adds nothing to it.
    m = re.search(r"\[ERROR\] \[(\d+\.\d+)\] \[sim\]: no /joint_commands for 0.50 s "
                  r"\(wall\): applying joint damping", sim.log())
    assert m, "the sim says why"
    noticed = float(m.group(1)) - wall_kill
    print(f"VMC killed at {t_kill:.2f} s sim; the sim damped after {noticed:.2f} s wall")
    assert noticed > 0.0, "the sim's first damping came after the kill"
    assert noticed < 0.5 + 1.0, "damping within command_timeout = 0.5 s (wall), + slack"
    t_damp = op.clock()
    op.wait_until(t_damp + 1.0, 30.0)  # still publishing, stepping in real time
    w = op.window(t_kill, t_damp + 1.0)
    print(f"damped: torso z {w['pos'][0, 2]:.3f} -> {w['pos'][-1, 2]:.3f} m")
    assert w["pos"][-1, 2] < 0.5, "the damped robot sank (no controller)"
    assert np.all(np.diff(w["t"]) > 0) and len(w["t"]) > 0.95 * (w["t"][-1] - t_kill) * 500
    wait_for(lambda: "FALL detected" in fsm.log(), 60.0, "the FSM to latch the collapse")
    t_restart = op.clock()  # no command may carry a stamp between the kill and this
    vmc2 = graph.start("scalf_vmc", "vmc", name="vmc_restarted")
    wait_for(lambda: "commands are back" in sim.log(), 60.0, "the sim to resume lockstep")
    # The resume time by the sim's own log: the probe's newest /clock can trail the sim by
    # a second of sim time on a loaded machine (a CI run read 0.7 s early: inside the ramp).
    m = re.search(r"commands are back: damping released at t = (\d+\.\d+) s", sim.log())
    assert m, sim.log()
    t_back = float(m.group(1))
    assert t_back > t_kill, "the resume came after the kill"
    assert "joined a running graph" in vmc2.log()
    # The collapsed robot is a fall (the FSM latched it while the VMC was dead): the new VMC
    # crouches until the operator resets it, then stands up.
    m = re.search(r"FALL detected at t = (\d+\.\d+) s: (height above ground [^;]*)",
                  fsm.log())
    assert m and t_kill < float(m.group(1)) < t_back, fsm.log()   # t_back: the resume
    wait_for(lambda: "reports a fall (height above ground" in vmc2.log(), 60.0,
             "the restarted VMC to crouch")
    client = probe.node.create_client(Trigger, "/gait_fsm/reset_fall")
    wait_for(client.service_is_ready, 30.0, "the reset service")
    fut = client.call_async(Trigger.Request())
    wait_for(fut.done, 30.0, "the reset answer")
    assert fut.result().success, fut.result().message
    wait_for(lambda: "the fall was reset at t = " in vmc2.log(), 60.0, "the stand-up")
    t_back = float(re.search(r"the fall was reset at t = (\d+\.\d+) s", vmc2.log()).group(1))
    op.wait_until(t_back + 2.0)
    w = op.window(t_back + 1.5, t_back + 2.0)
    z, v_xy = w["pos"][:, 2], np.linalg.norm(w["vel"][:, :2], axis=1)
    contacts = [all(m.contact) for m in probe.snapshot("/foot_contacts")[-50:]]
    stance = [m.num_stance for m in probe.snapshot("/force_distribution")[-50:]]
    print(f"restarted at {t_back:.2f} s: z {z.min():.3f}..{z.max():.3f} m, |v_xy| <= "
          f"{v_xy.max():.3f} m/s, four feet down {sum(contacts)}/50, QP stance {set(stance)}")
    assert abs(z.mean() - 0.81) < 0.03 and z.max() - z.min() < 0.01, "standing still"
    assert v_xy.max() < 0.1 and all(contacts) and set(stance) == {4}, "a stand, not a trot"
    assert probe.last("/gait_state").gait == GaitState.STAND, "the FSM stands after a fall"
    wait_for(lambda: "reports STAND: following the gait" in vmc2.log(), 60.0,
             "the restarted VMC to follow the FSM's STAND")
    graph.stop_child(rec, signal.SIGINT, timeout=20.0)
    assert rec.proc.returncode == 0, rec.log()[-3000:]
    t_end = op.clock()
    with open_bag(tmp_path / "bag") as bag:
        assert isinstance(bag, RosbagsBag), "a closed bag rosbags reads"
        gt = sorted(m.log_time for m in bag.raw_messages("/ground_truth/odom"))
        cmds = sorted(m.log_time for m in bag.raw_messages("/joint_commands"))
    gt_s, cmd_s = np.array(gt) * 1e-9, np.array(cmds) * 1e-9
    span = gt_s[(gt_s >= t_kill - 0.2) & (gt_s <= t_end - 0.5)]
    ticks = round((span[-1] - span[0]) * 500) + 1
    print(f"bag: {len(gt)} /ground_truth/odom ({len(set(gt))} stamps) {gt_s[0]:.2f}.."
          f"{gt_s[-1]:.2f} s, {len(set(span))} of {ticks} ticks in [{span[0]:.2f}, "
          f"{span[-1]:.2f}] s; /joint_commands until {cmd_s[cmd_s <= t_kill + 0.1].max():.2f} s"
          f" and from {cmd_s[cmd_s > t_kill + 0.1].min():.2f} s; "
          f"{rec.log().strip().splitlines()[-5]}")
    assert span[0] < t_kill and span[-1] > t_end - 0.6, "the damped part and the restart"
    assert len(set(span)) >= 0.98 * ticks, "the recorder kept up (it counts what it lost)"
    # t_kill is the probe's newest /clock, which trails the sim by a few ticks: a CI run
    # had the VMC's last commands 3 ticks after it (1.314, 1.316 s for t_kill 1.31 s). The
    # window ends where the new VMC is started: t_back (seen in the sim's log) came after
    # the new VMC's first commands in another CI run.
    gap = cmd_s[(cmd_s > t_kill + KILL_CLOCK_SLACK) & (cmd_s < t_restart)]
    assert len(gap) == 0, "no commands while the VMC was dead"


@pytest.mark.parametrize("victim", ["gait_fsm", "planner", "estimator"])
def test_dead_input_node_makes_the_vmc_stand(graph, probe, victim: str) -> None:
    """SIGKILL of the gait FSM, the planner or the estimator during a 0.5 m/s trot: the VMC
    notices (stale /gait_state or /leg_targets by their stamps against sim time; no
    /torso_state for torso_state_wait) and stands on four feet; the sim keeps getting
    commands (no damping) and the robot stops walking. Then the node is restarted: the VMC
    follows it again (a restarted FSM begins in STAND) and a new trot request walks."""
    op = Operator(probe)
    for topic, typ in (("/gait_state", GaitState), ("/leg_targets", LegTargets),
                       ("/force_distribution", ForceDistribution),
                       ("/foot_contacts", FootContacts)):
        probe.subscribe(topic, typ, QOS)
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 0.8)
    t_kill = op.clock()
    _kill(_child(graph, victim))
    vmc, sim = _child(graph, "vmc"), _child(graph, "sim")
    notice = {"gait_fsm": r"\[ERROR\].*/gait_state is stale .*holding a stand",
              "planner": r"\[ERROR\].*/leg_targets is stale .*holding a stand",
              "estimator": r"\[ERROR\].*: the estimator is gone; holding a stand"}
    wait_for(lambda: _count(vmc, notice[victim]), 60.0, f"the VMC to notice the {victim}")
    t_end = op.clock() + 2.0
    op.wait_until(t_end)
    graph.assert_running()
    if "applying joint damping" in sim.log():
        # Seen once in CI (planner): right at the SIGKILL, DDS delivery between the
        # surviving nodes stalled (the VMC also missed /torso_state for 0.4 s), so lockstep
        # stalled until the sim's command timeout damped the joints. Damping is a safe
        # outcome (issue 11), but the commands must come back and the stand checks below
        # still hold.
        assert "commands are back: damping released" in sim.log(), sim.log()
        print(f"NOTE: the sim damped for a while after the {victim} was killed:\n"
              f"{sim.log()}\n{vmc.log()}")
    assert _count(vmc, notice[victim]) == 1, "said once"
    w = op.window(t_kill - 1.0, t_end)
    v_before = float(np.linalg.norm(w["vel"][(w["t"] < t_kill) & (w["t"] > t_kill - 0.5), :2],
                                    axis=1).mean())
    late = w["pos"][w["t"] > t_end - 0.5]
    v_after = float(np.linalg.norm(late[-1, :2] - late[0, :2])) / 0.5  # mean speed
    feet = [all(m.contact) for m in probe.snapshot("/foot_contacts")
            if ns_of(m) > (t_end - 0.5) * 1e9]
    print(f"{victim} killed at {t_kill:.2f} s: speed {v_before:.2f} -> {v_after:.3f} m/s, "
          f"four feet down in {sum(feet)} of {len(feet)} ticks of the last 0.5 s")
    assert v_before > 0.3 and v_after < 0.1, "it stopped walking"
    assert len(feet) > 200 and all(feet), "on four feet"
    _assert_up(op, t_kill - 1.0, t_end)
    if victim != "estimator":
        # The stand began at most input_timeout (0.1 s sim) after the last gait input.
        last = max(ns_of(m) for topic in ("/gait_state", "/leg_targets")
                   for m in probe.snapshot(topic) if ns_of(m) <= t_end * 1e9
                   and (topic == "/leg_targets" or victim == "gait_fsm"))
        fd = sorted(probe.snapshot("/force_distribution"), key=ns_of)
        stand_from = next(ns_of(m) for i, m in enumerate(fd) if ns_of(m) > last
                          and all(x.num_stance == 4 for x in fd[i:]))
        print(f"  last {victim} input {last * 1e-9:.3f} s, four-foot QP from "
              f"{stand_from * 1e-9:.3f} s")
        assert stand_from - last <= 0.1e9 + 4_000_000
    # Restart mid-run: the VMC follows the new node, and a new trot request walks again.
    pkg = dict((exe, pkg) for pkg, exe in NODES)[victim]
    new = graph.start(pkg, victim, name=f"{victim}_restarted")
    back = {"gait_fsm": "/gait_state is current again", "planner": "/leg_targets is current "
            "again", "estimator": "/torso_state is back: leaving the joint PD stand"}
    wait_for(lambda: back[victim] in vmc.log(), 120.0, f"the VMC to follow the new {victim}")
    # The planner answers the new node too, and the VMC follows every input again: a restarted
    # estimator is discovered by the VMC and the planner one at a time (CI run of 0a02720: the
    # VMC left its joint PD stand 2.5 s of wall time before the planner's /leg_targets came).
    t_restart = op.clock()
    wait_for(lambda: any(ns_of(m) > t_restart * 1e9 for m in probe.snapshot("/leg_targets"))
             and not _stale_outstanding(vmc), 120.0, "the VMC to follow every input again")
    t_back = op.clock()
    if victim == "gait_fsm":  # the probe may trail the VMC: wait for its data
        def new_states() -> list:
            return [m for m in probe.snapshot("/gait_state") if ns_of(m) > t_end * 1e9]
        wait_for(new_states, 60.0, "the restarted FSM's /gait_state at the probe")
        first = min(new_states(), key=ns_of)
        assert first.gait == GaitState.STAND, "a restarted FSM begins in STAND"
    t_walk = trot(op, probe, 0.5)
    op.wait_until(t_walk + 2.0)
    w = op.window(t_walk + 1.0, t_walk + 2.0)
    v = float(np.linalg.norm(w["pos"][-1, :2] - w["pos"][0, :2]))
    print(f"  {victim} restarted: the VMC took the new node at {t_restart:.2f} s, every "
          f"input at {t_back:.2f} s; trot requested, "
          f"{v:.2f} m/s over [{t_walk + 1.0:.1f}, {t_walk + 2.0:.1f}] s")
    assert v > 0.3, "walking again after the restart"
    _assert_up(op, t_kill - 1.0, t_walk + 2.0)
    assert new.proc.poll() is None


STALL_NOTICE = {  # the survivors' line once the stopped node is noticed
    "sim": ("vmc", r"\[ERROR\].*/joint_states: no live publisher"),
    "gait_fsm": ("vmc", r"\[ERROR\].*/gait_state is stale .*holding a stand"),
    "planner": ("vmc", r"\[ERROR\].*/leg_targets is stale .*holding a stand"),
    "estimator": ("vmc", r"\[ERROR\].*: the estimator is gone; holding a stand"),
    "vmc": ("sim", r"applying joint damping")}
STALL_BACK = {  # ... and once it is back
    "sim": ("vmc", "/joint_states: a live publisher is back"),
    "gait_fsm": ("vmc", "/gait_state is current again"),
    "planner": ("vmc", "/leg_targets is current again"),
    "estimator": ("vmc", "/torso_state is back: leaving the joint PD stand"),
    "vmc": ("sim", "commands are back: damping released")}


@pytest.mark.parametrize("victim", list(STALL_NOTICE))
def test_stalled_node_is_noticed_and_followed_again_after_it_resumes(graph, probe,
                                                                      victim: str) -> None:
    """SIGSTOP (alive but silent) of a node during a 0.5 m/s trot, held until the others
    have said so, then SIGCONT: the VMC holds a stand on stale gait inputs or without the
    estimate, the sim damps without commands, a stopped sim loses its DDS liveliness (its
    participant stops asserting it; lockstep waits); after the node resumes the others say
    it is back once, the graph runs on, and the robot is up."""
    op = Operator(probe)
    for topic, typ in (("/gait_state", GaitState), ("/force_distribution", ForceDistribution)):
        probe.subscribe(topic, typ, QOS)
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 0.8)
    node = _child(graph, victim)
    (who, notice), (_, back) = STALL_NOTICE[victim], STALL_BACK[victim]
    witness = _child(graph, who)
    t_stop = op.clock()
    os.killpg(node.proc.pid, signal.SIGSTOP)
    try:
        wait_for(lambda: _count(witness, notice), 60.0, f"the {who} to notice the {victim}")
        t_noticed = op.clock()
        if victim != "sim":  # the graph goes on without it (the sim damps without the VMC)
            wait_for(lambda: op.clock() > t_noticed + 0.2, 60.0, "sim time to go on")
    finally:
        os.killpg(node.proc.pid, signal.SIGCONT)
    t_cont = op.clock()
    wait_for(lambda: back in witness.log(), 60.0, f"the {who} to follow the {victim} again")
    t_end = op.clock() + 1.0
    op.wait_until(t_end)
    graph.assert_running()
    print(f"{victim} stopped at {t_stop:.2f} s, noticed by the {who} at {t_noticed:.2f} s, "
          f"resumed at {t_cont:.2f} s; gait at the end {probe.last('/gait_state').gait}\n"
          f"{witness.log()[-1500:]}")
    assert _count(witness, notice) == 1 and witness.log().count(back) == 1, "said once"
    if victim != "vmc":
        assert "applying joint damping" not in _child(graph, "sim").log(), \
            "the sim kept getting commands"
        _assert_up(op, t_stop - 0.5, t_end)


def test_sim_sigkill_is_noticed_by_every_node_through_dds_liveliness(graph, probe) -> None:
    """SIGKILL of the sim during a trot: every node that reads it (estimator, VMC, FSM,
    planner) says once that its sensor topic has no live publisher, within the liveliness
    lease (plus slack), and keeps running; nothing crashes."""
    op = Operator(probe)
    probe.subscribe("/gait_state", GaitState, QOS)
    start_graph(graph, probe)
    op.wait_until(0.3, 90.0)
    op.wait_until(trot(op, probe, 0.5) + 0.5)
    for name in ("estimator", "vmc", "gait_fsm", "planner"):
        assert "no live publisher" not in _child(graph, name).log(), name
    wall_kill = time.time()
    _kill(_child(graph, "sim"))
    topic = {"estimator": "/joint_states", "vmc": "/joint_states", "gait_fsm": "/foot_contacts",
             "planner": "/joint_states"}
    pattern = {n: rf"\[ERROR\] \[(\d+\.\d+)\] \[{n}\]: {t}: no live publisher \(DDS "
               r"liveliness lost, lease 1 s\): the sim is gone" for n, t in topic.items()}
    for name in topic:
        child = _child(graph, name)
        wait_for(lambda: re.search(pattern[name], child.log()), 30.0, f"{name} to notice")
    lags = {n: float(re.search(pattern[n], _child(graph, n).log()).group(1)) - wall_kill
            for n in topic}
    print("noticed the dead sim after (wall): "
          + ", ".join(f"{n} {lag:.2f} s" for n, lag in lags.items()))
    assert all(0.0 < lag < 1.0 + 2.0 for lag in lags.values()), "within the lease + slack"
    assert all(_count(_child(graph, n), pattern[n]) == 1 for n in topic), "said once"
    graph.assert_running()


def test_qp_failures_use_the_fallback_and_the_trot_goes_on(graph, probe) -> None:
    """100 forced QP failures (0.2 s) in trot: each tick reports STATUS_FALLBACK and counts
    it (the previous solution for 10 ticks, then the static split), the robot stays up and
    trots on."""
    fail_at, n = 2.0, 100
    op = Operator(probe)
    probe.subscribe("/force_distribution", ForceDistribution, QOS)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    start_graph(graph, probe, vmc={"test_qp_fail_at": fail_at, "test_qp_fail_ticks": n})
    op.wait_until(0.3, 90.0)
    t_trot = trot(op, probe)
    assert t_trot < fail_at - 0.5, "trotting before the failures (the FSM started late)"
    t_end = fail_at + 1.5
    op.wait_until(t_end)
    fd = sorted({ns_of(m): m for m in probe.snapshot("/force_distribution")}.items())
    t0 = int(fail_at * 1e9)
    before = [m for t, m in fd if t < t0]
    during = [m for t, m in fd if t >= t0][:n]
    after = [m for t, m in fd if t >= t0][n:]
    assert before and len(during) == n, (
        f"/force_distribution at the probe: {len(before)} ticks before {fail_at} s, "
        f"{len(during)} from it, first at {fd[0][0] * 1e-9 if fd else None} s")
    base = before[-1].fallback_count
    print(f"QP: fallback_count {base} before, {during[-1].fallback_count} after {n} forced "
          f"failures, {after[-1].fallback_count} at {t_end:.1f} s; statuses after: "
          f"{sorted({m.status for m in after})}, residual during: max "
          f"{max(m.residual_force for m in during):.0f} N")
    assert all(m.status == ForceDistribution.STATUS_FALLBACK for m in during)
    assert [m.fallback_count for m in during] == list(range(base + 1, base + n + 1))
    assert after[0].status == ForceDistribution.STATUS_SOLVED, "solved again"
    assert "TEST HOOK: the next 100 QP solves fail" in _child(graph, "vmc").log()
    assert probe.last("/gait_state").gait == GaitState.TROT
    assert sum(m.num_stance == 2 for m in after) > 0.6 * len(after), "diagonal pairs: a trot"
    _assert_up(op, t_trot, t_end)


SENSOR_FAULTS = {
    "imu_dropout": {"fault_imu_dropout_prob": 0.05},
    "stuck_contact": {"fault_contact_foot": 0, "fault_contact_mode": "stuck"},
    "noisy_contact": {"fault_contact_foot": 0, "fault_contact_mode": "noisy",
                      "fault_contact_prob": 0.1},
}


@pytest.mark.parametrize("fault", list(SENSOR_FAULTS))
def test_sensor_faults_are_flagged_and_the_trot_goes_on(graph, probe, fault: str) -> None:
    """Sensor faults injected by the sim from 1.0 s of a 0.3 m/s trot: the estimator flags
    them in /torso_state.faults (every NaN IMU sample; the stuck sensor by kinematics; the
    noisy flag by its load), the robot stays up and trots on."""
    op = Operator(probe)
    probe.subscribe("/torso_state", TorsoState, QOS)
    probe.subscribe("/gait_state", GaitState, QOS, keep=5)
    probe.subscribe("/imu", Imu, QOS)
    probe.subscribe("/foot_contacts", FootContacts, QOS)
    start_graph(graph, probe, sim={"fault_start": 1.0, **SENSOR_FAULTS[fault]})
    op.wait_until(0.3, 90.0)
    t_end = max(3.5, trot(op, probe, 0.3) + 2.0)
    op.wait_until(t_end)
    ts = {ns_of(m): m.faults for m in probe.snapshot("/torso_state") if ns_of(m) <= t_end * 1e9}

    def flagged(bit: int, t0: float = 1.0) -> set[int]:
        return {t for t, f in ts.items() if f & bit and t >= t0 * 1e9}

    assert not any(f for t, f in ts.items() if t < 1.0e9), "no fault before the injection"
    bits = {n: len(flagged(b)) for n, b in (("imu", TorsoState.FAULT_IMU_DROPOUT),
                                            ("contact", TorsoState.FAULT_CONTACT),
                                            ("slip", TorsoState.FAULT_SLIP))}
    est = _child(graph, "estimator")
    if fault == "imu_dropout":
        nan = {ns_of(m) for m in probe.snapshot("/imu") if math.isnan(m.angular_velocity.x)
               and ns_of(m) <= t_end * 1e9}
        print(f"{fault}: {len(nan)} NaN IMU samples, fault bits {bits}")
        assert len(nan) > 30 and flagged(TorsoState.FAULT_IMU_DROPOUT) == nan
    elif fault == "stuck_contact":
        sim = _child(graph, "sim")
        print(f"{fault}: fault bits {bits} in {len(ts) - 500} ticks; "
              f"{re.search(r'fault injection: .*', sim.log()).group(0)}")
        assert len(flagged(TorsoState.FAULT_CONTACT, 1.5)) > 0.2 * (t_end - 1.5) * 500
    else:
        injected = {ns_of(m) for m in probe.snapshot("/foot_contacts") if ns_of(m) >= 1.0e9
                    and ns_of(m) <= t_end * 1e9
                    and m.contact[0] != (math.hypot(m.force[0].x, m.force[0].y,
                                                    m.force[0].z) > 1.0)}
        got = flagged(TorsoState.FAULT_CONTACT)
        print(f"{fault}: {len(injected)} inverted flags, {len(got)} flagged, bits {bits}")
        # Nearly every inversion is flagged (not those inside a touch-down's load ramp);
        # a few other ticks may carry the kinematic contact check's bit.
        assert len(got & injected) >= 0.8 * len(injected) > 50
        assert len(got - injected) <= 0.1 * len(injected)
        assert _count(est, r"\[WARN\].*foot 0: contact flag .* faulty contact sensor") == 1
    w = op.window(t_end - 1.5, t_end)
    print(f"  mean vx {w['vel'][:, 0].mean():.3f} m/s (command 0.3)")
    assert probe.last("/gait_state").gait == GaitState.TROT
    assert w["vel"][:, 0].mean() > 0.2, "it trots on"
    _assert_up(op, 1.0, t_end)


def _group_pids(pgid: int) -> list[int]:
    """PIDs of the processes in process group `pgid` (a `ros2 run` child and what it runs)."""
    out = []
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[2]) == pgid:
                out.append(int(d.name))
    return out


def _environ(pid: int) -> dict[str, str]:
    raw = Path(f"/proc/{pid}/environ").read_bytes().split(b"\0")
    return dict(x.decode(errors="replace").split("=", 1) for x in raw if b"=" in x)


def _udp_sockets(pid: int) -> list[tuple[str, int]]:
    """(local address, port) of the process's IPv4/IPv6 UDP sockets."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = []
    for table in ("udp", "udp6"):
        for line in Path(f"/proc/{pid}/net/{table}").read_text().splitlines()[1:]:
            cols = line.split()
            if cols[9] in inodes:
                addr, port = cols[1].split(":")
                if table == "udp":
                    ip = ".".join(str(b) for b in reversed(bytes.fromhex(addr)))
                else:
                    ip = "::" if int(addr, 16) == 0 else addr
                out.append((ip, int(port, 16)))
    return out


def test_graph_is_local_and_isolated_by_domain(graph, probe, domain_id: int) -> None:
    """scripts/env.sh keeps Fast DDS on 127.0.0.1 without shared memory (the range
    SYSTEM_DEFAULT and scripts/fastdds_localhost.xml); every process a test starts has that
    and the test's own ROS_DOMAIN_ID; the DDS ports of the domain listen on 127.0.0.1 only; no
    process of the sim maps a Fast DDS shared-memory segment; a probe on another domain sees
    nothing of the graph."""
    import subprocess
    from rosgraph_msgs.msg import Clock
    from harness import Probe

    clean = {k: v for k, v in os.environ.items()
             if not k.startswith(("ROS_", "FASTRTPS_"))}
    res = subprocess.run(["bash", "-c", "source scripts/env.sh && echo "
                          "$ROS_AUTOMATIC_DISCOVERY_RANGE $FASTRTPS_DEFAULT_PROFILES_FILE"],
                         cwd=ROOT, env=clean, capture_output=True, text=True, timeout=60)
    assert res.stdout.split() == ["SYSTEM_DEFAULT",
                                  str(ROOT / "scripts" / "fastdds_localhost.xml")]
    other = Probe(1 + (domain_id + 50) % 100, name="other_domain_probe")
    try:
        other.subscribe("/clock", Clock, QOS)
        probe.subscribe("/clock", Clock, QOS)
        sim = graph.start("scalf_sim", "sim", params={"command_timeout": 0.5})
        wait_for(lambda: probe.count("/clock") >= 10, 60.0, "tick 0 re-sent 10 times")
        assert other.count("/clock") == 0, "another domain sees nothing"
        assert other.node.count_publishers("/clock") == 0
        assert "/joint_states" not in other.topic_types()
    finally:
        other.close()
    pids = _group_pids(sim.proc.pid)
    node = next(p for p in pids if "scalf_sim/sim" in Path(f"/proc/{p}/cmdline").read_text())
    for pid in pids:
        env = _environ(pid)
        assert env.get("ROS_DOMAIN_ID") == str(domain_id), pid
        assert env.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "SYSTEM_DEFAULT", pid
        assert env.get("FASTRTPS_DEFAULT_PROFILES_FILE", "").endswith("fastdds_localhost.xml")
    # Shared memory stalled lockstep for 0.33 s whenever a process joined the domain
    # (scripts/fastdds_localhost.xml): the sim must not use it.
    shm = [line.split()[-1] for line in Path(f"/proc/{node}/maps").read_text().splitlines()
           if "/dev/shm/fastrtps" in line]
    assert not shm, f"the sim maps Fast DDS shared memory: {sorted(set(shm))}"
    base = 7400 + 250 * domain_id  # RTPS well-known ports of the domain
    socks = _udp_sockets(node)
    dds = [(ip, port) for ip, port in socks if base <= port < base + 250]
    print(f"sim (pid {node}, domain {domain_id}): UDP sockets {sorted(socks)}")
    assert dds and all(ip == "127.0.0.1" for ip, _ in dds), "the domain's ports: loopback only"


HOG = "import time\nend = time.monotonic() + {s}\nwhile time.monotonic() < end:\n    pass\n"


def _locksteptrot(graph, probe, t_end: float) -> tuple[np.ndarray, float]:
    """Trot from the start (FSM initial_request trot) with a push stamped 1.5 s, every tick
    up to t_end: (ticks, 14) ground truth (stamp, position, quaternion, body twist), wall
    time. The sim waits at tick 0 (re-sending it) until the VMC, started last once every
    other node is in the graph, sends the first command: the run does not depend on start-up
    timing."""
    op = Operator(probe)
    dist = probe.node.create_publisher(WrenchStamped, "/disturbance", QOS)
    graph.start("scalf_sim", "sim", params={"command_timeout": 2.0})
    wait_for(lambda: probe.count("/ground_truth/odom") > 0, 60.0, "tick 0 at the probe")
    wait_for(lambda: dist.get_subscription_count() > 0, 60.0, "the sim's /disturbance")
    push = WrenchStamped()
    push.header.stamp.sec, push.header.stamp.nanosec = 1, 500_000_000
    push.wrench.force.y = 1500.0
    dist.publish(push)
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_gait_fsm", "gait_fsm", params={"initial_request": "trot"})
    graph.start("scalf_planner", "planner")
    wait_for_gait_nodes(probe.node)
    # Lockstep is deterministic while no gait input lags more than the VMC's input_wait
    # (wall); past it the VMC goes on with the newest inputs and warns. With the hog, the
    # default 0.4 s was exceeded in CI while Fast DDS used shared memory, which stalled a
    # writer for 0.33 s at each new match (scripts/fastdds_localhost.xml); the hog then adds
    # its share. 1.5 s leaves room for a loaded machine and stays below the sim's 2 s
    # command timeout.
    graph.start("scalf_vmc", "vmc", params={"input_wait": 1.5})
    wait_for(lambda: op.clock() > 0.0, 60.0, "the first step")
    t0 = time.monotonic()
    op.wait_until(t_end)
    wall = time.monotonic() - t0
    rows = {ns_of(m): m for m in probe.snapshot("/ground_truth/odom") if ns_of(m) <= t_end * 1e9}
    out = []
    for t in sorted(rows):
        p, tw = rows[t].pose.pose, rows[t].twist.twist
        out.append((t, p.position.x, p.position.y, p.position.z, p.orientation.x,
                    p.orientation.y, p.orientation.z, p.orientation.w, tw.linear.x,
                    tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z))
    for child in graph.children:  # a wait that timed out is the usual reason of a diff
        for line in child.log().splitlines():
            if "[WARN]" in line or "[ERROR]" in line:
                print(f"  {child.name}: {line}")
    return np.array(out), wall


def test_cpu_hog_gives_the_same_lockstep_trajectory(graph, probe, tmp_path: Path) -> None:
    """A short lockstep trot with a push, once idle and once with a busy-loop process on the
    other core: bitwise-identical ground truth, so identical metrics."""
    import subprocess
    import sys
    from harness import Graph, Probe, next_domain_id

    t_end = 2.5

    def timed_out(g) -> bool:
        """The VMC stopped waiting for a lagging gait input (lockstep no longer holds)."""
        return any("waited input_wait" in c.log() for c in g.children
                   if c.name.startswith("vmc"))

    a, wall_a = _locksteptrot(graph, probe, t_end)
    assert not timed_out(graph), "a gait input lagged past input_wait in the idle run"
    # The idle graph goes on stepping flat out once the probe stops waiting: stop it, so the
    # hogged run shares the machine with the hog alone (with both, a woken node waited up to
    # 0.3 s for a CPU: docs/robustness.md, "Late matches and the hog test").
    problems = graph.stop()
    assert not problems, problems
    hog = subprocess.Popen([sys.executable, "-c", HOG.format(s=300)])
    try:
        if len(os.sched_getaffinity(0)) > 1:
            os.sched_setaffinity(hog.pid, {max(os.sched_getaffinity(0))})
        (tmp_path / "hogged").mkdir()
        g2 = Graph(domain_id=next_domain_id(), log_dir=tmp_path / "hogged")
        p2 = Probe(g2.domain_id)
        try:
            b, wall_b = _locksteptrot(g2, p2, t_end)
        finally:
            p2.close()
            problems = g2.stop()
        assert not problems, problems
        assert hog.poll() is None, "the hog ran throughout"
    finally:
        hog.kill()
        hog.wait()
    assert not timed_out(g2), "a gait input lagged past input_wait in the hogged run"
    ticks = round(t_end * 500) + 1
    print(f"idle {wall_a:.1f} s wall, with the hog {wall_b:.1f} s wall for {ticks} ticks; "
          f"push moved y by {a[-1, 2] - a[0, 2]:.3f} m; metrics idle/hog: mean vx "
          f"{a[:, 8].mean():.6f}/{b[:, 8].mean():.6f}, min z {a[:, 3].min():.6f}/"
          f"{b[:, 3].min():.6f}")
    assert a.shape == b.shape == (ticks, 14), "every tick"
    assert abs(a[-1, 2] - a[0, 2]) > 0.01, "the push acted"
    assert np.array_equal(a, b), f"{int((a != b).any(axis=1).sum())} ticks differ"
