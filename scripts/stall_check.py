"""Measure lockstep stalls: the trot graph of the tests, timed at a probe, while processes join.

Starts sim, estimator, gait FSM (trot), planner and VMC in lockstep on a fresh domain, then for
--seconds (wall) timestamps every /clock at a probe. With --joins it starts a node with four
subscriptions every 8 s and SIGKILLs it 4 s later; with --hog a busy loop runs on the last CPU.
It prints one JSON line (sim seconds, ticks, every /clock gap over --gap s wall with the sim
time it stood at, VMC input waits) and, per gap, which topic came late. --shm runs the graph
with the range LOCALHOST (rmw_fastrtps then adds shared memory) instead of our profile, to
compare (docs/robustness.md, "Lockstep stalls").

    source scripts/env.sh && python scripts/stall_check.py --seconds 100 --joins [--shm]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))

JOINER = """
import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from scalf_msgs.msg import TorsoState
from sensor_msgs.msg import Imu, JointState
rclpy.init()
node = rclpy.create_node("stall_check_joiner")
qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
for topic, kind in (("/clock", Clock), ("/joint_states", JointState), ("/imu", Imu),
                    ("/torso_state", TorsoState)):
    node.create_subscription(kind, topic, lambda m: None, qos)
rclpy.spin(node)
"""
CHAIN = ("/joint_states", "/torso_state", "/gait_state", "/leg_targets", "/joint_commands")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall time measured [s]")
    ap.add_argument("--joins", action="store_true", help="a process joins and is killed")
    ap.add_argument("--hog", action="store_true", help="busy loop on the last CPU")
    ap.add_argument("--shm", action="store_true", help="range LOCALHOST (shared memory)")
    ap.add_argument("--profile", help="with --shm: this Fast DDS profile (default: none)")
    ap.add_argument("--gap", type=float, default=0.1, help="report /clock gaps over this [s]")
    ap.add_argument("--logs", type=Path, default=ROOT / "out" / "stall_check")
    args = ap.parse_args()

    import harness
    if args.shm:
        def with_shm(env):
            out = dict(env)
            out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
            out.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
            if args.profile:
                out["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(Path(args.profile).resolve())
            return out
        harness.localhost_dds_env = with_shm
        os.environ.pop("FASTRTPS_DEFAULT_PROFILES_FILE", None)
        os.environ.update(with_shm(os.environ))
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from scalf_msgs.msg import GaitState, LegTargets, TorsoState
    from sensor_msgs.msg import JointState

    args.logs.mkdir(parents=True, exist_ok=True)
    graph = harness.Graph(domain_id=harness.next_domain_id(), log_dir=args.logs)
    probe = harness.Probe(graph.domain_id)
    qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    clock: list[tuple[float, float]] = []
    chain: list[tuple[float, str, float]] = []
    probe.node.create_subscription(Clock, "/clock", lambda m: clock.append(
        (time.monotonic(), m.clock.sec + m.clock.nanosec * 1e-9)), qos)
    for topic, kind in zip(CHAIN, (JointState, TorsoState, GaitState, LegTargets, JointState)):
        probe.node.create_subscription(kind, topic, (lambda t: lambda m: chain.append(
            (time.monotonic(), t, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)))(topic),
            qos)
    hog = None
    if args.hog:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        os.sched_setaffinity(hog.pid, {max(os.sched_getaffinity(0))})
    events: list[tuple[str, float]] = []
    try:
        graph.start("scalf_sim", "sim", params={"command_timeout": 2.0})
        graph.start("scalf_estimator", "estimator")
        graph.start("scalf_gait_fsm", "gait_fsm", params={"initial_request": "trot"})
        graph.start("scalf_planner", "planner")
        harness.wait_for(lambda: probe.node.count_publishers("/leg_targets"), 60.0,
                         "the planner")
        graph.start("scalf_vmc", "vmc")
        harness.wait_for(lambda: clock and clock[-1][1] > 0.0, 90.0, "the first step")
        t0 = time.monotonic()
        while time.monotonic() - t0 < args.seconds:
            if not args.joins:
                time.sleep(0.5)
                continue
            events.append(("join", round(time.monotonic() - t0, 2)))
            joiner = subprocess.Popen([sys.executable, "-c", JOINER], env=graph.env(),
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            time.sleep(4.0)
            events.append(("kill", round(time.monotonic() - t0, 2)))
            joiner.kill()
            joiner.wait()
            time.sleep(4.0)
    finally:
        if hog is not None:
            hog.kill()
        probe.close()
        graph.stop()
    a = [c for c in clock if c[0] >= t0]
    gaps = [{"wall_gap": round(a[i][0] - a[i - 1][0], 3), "sim": round(a[i - 1][1], 3),
             "at_wall": round(a[i - 1][0] - t0, 2)}
            for i in range(1, len(a)) if a[i][0] - a[i - 1][0] > args.gap]
    waits = sum(c.log().count("waited input_wait") for c in graph.children)
    dds = (f"LOCALHOST (shared memory), profile {args.profile or 'none'}" if args.shm
           else "SYSTEM_DEFAULT, scripts/fastdds_localhost.xml (UDP)")
    print(json.dumps({"dds": dds,
                      "wall_s": args.seconds, "sim_s": round(a[-1][1] - a[0][1], 3),
                      "ticks": len(a), "gaps": gaps, "vmc_input_waits": waits,
                      "events": events}))
    for g in gaps:  # which hop came late: the last chain messages before the gap ended
        start = g["at_wall"] + t0
        late = [(round(w - start, 3), t, round(s, 3)) for w, t, s in chain
                if start <= w <= start + g["wall_gap"] + 0.002]
        print(f"gap {g['wall_gap']} s at sim {g['sim']}: {late[-6:]}")


if __name__ == "__main__":
    main()
