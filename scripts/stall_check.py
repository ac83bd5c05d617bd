"""Measure lockstep stalls: the trot graph of the tests, timed at a probe, under load.

Starts sim, estimator, gait FSM (trot), planner and VMC in lockstep on a fresh domain, then for
--seconds (wall) timestamps every /clock at a probe. With --joins it starts a node with four
subscriptions every 8 s and SIGKILLs it 4 s later; with --hog a busy loop runs on the last CPU;
with --background another lockstep graph runs free on another domain (as the idle graph of
test_cpu_hog does during its hogged run). For each run it prints one JSON line (sim seconds,
ticks, every /clock gap over --gap s wall with the sim time it stood at, VMC input waits, UDP
receive-buffer drops) and, per gap, which topic came late and each process's on-CPU and
run-queue wait time over the gap (scripts/sched_sampler.py: "starved: NODE" or "idle").
--repeat N runs it N times and ends with a summary line. --shm runs the graph with the range
LOCALHOST (rmw_fastrtps then adds shared memory) instead of our profile, to compare
(docs/robustness.md, "Lockstep stalls").

    source scripts/env.sh && python scripts/stall_check.py --seconds 100 --joins [--shm]
    source scripts/env.sh && python scripts/stall_check.py --seconds 20 --hog --background \
        --repeat 50 --gap 0.2
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from sched_sampler import SchedSampler, classify, udp_counters, udp_drops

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


def _start_graph(harness, graph, input_wait: float, node) -> None:
    """The lockstep trot graph of the tests, the VMC last, once `node` (a probe's node on
    the graph's domain) sees the estimator, FSM and planner in the graph, as
    test_cpu_hog_gives_the_same_lockstep_trajectory waits."""
    graph.start("scalf_sim", "sim", params={"command_timeout": 2.0})
    graph.start("scalf_estimator", "estimator")
    graph.start("scalf_gait_fsm", "gait_fsm", "--ros-args", "--log-level", "gait_fsm:=debug",
                params={"initial_request": "trot"})
    graph.start("scalf_planner", "planner")
    from graph_helpers import wait_for_gait_nodes
    wait_for_gait_nodes(node, 90.0)
    graph.start("scalf_vmc", "vmc", "--ros-args", "--log-level", "vmc:=debug",
                params={"input_wait": input_wait})


def run_once(args, harness) -> dict:
    """One measured run; returns its JSON-able result."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock
    from scalf_msgs.msg import GaitState, LegTargets, TorsoState
    from sensor_msgs.msg import JointState

    for sub in ("measured", "background"):
        (args.logs / sub).mkdir(parents=True, exist_ok=True)
    graph = harness.Graph(domain_id=harness.next_domain_id(), log_dir=args.logs / "measured")
    background = None
    if args.background:
        background = harness.Graph(domain_id=harness.next_domain_id(),
                                   log_dir=args.logs / "background")
        bg_probe = harness.Probe(background.domain_id, name="stall_check_bg")
        _start_graph(harness, background, args.input_wait, bg_probe.node)
        bg_probe.close()
    probe = harness.Probe(graph.domain_id)
    qos = QoSProfile(depth=5000, reliability=ReliabilityPolicy.RELIABLE)
    clock: list[tuple[float, float]] = []
    chain: list[tuple[float, str, float]] = []
    # Times are the DDS source timestamps (when the publisher wrote), on the monotonic clock:
    # a gap is the sim's, not the probe's (the probe's thread is starved too under load).
    mono = time.monotonic() - time.time()

    def sent(info) -> float:
        return info["source_timestamp"] * 1e-9 + mono

    probe.node.create_subscription(Clock, "/clock", lambda m, info: clock.append(
        (sent(info), m.clock.sec + m.clock.nanosec * 1e-9)), qos)
    for topic, kind in zip(CHAIN, (JointState, TorsoState, GaitState, LegTargets, JointState)):
        probe.node.create_subscription(kind, topic, (lambda t: lambda m, info: chain.append(
            (sent(info), t, m.header.stamp.sec + m.header.stamp.nanosec * 1e-9)))(topic),
            qos)
    hog = None
    if args.hog:
        hog = subprocess.Popen([sys.executable, "-c", "while True: pass"])
        os.sched_setaffinity(hog.pid, {max(os.sched_getaffinity(0))})
    events: list[tuple[str, float]] = []
    sampler = None
    udp0 = udp_counters()
    try:
        _start_graph(harness, graph, args.input_wait, probe.node)
        harness.wait_for(lambda: clock and clock[-1][1] > 0.0, 90.0, "the first step")
        pids = {c.name: c.proc.pid for c in graph.children}
        pids["probe (this process)"] = os.getpid()
        if background is not None:
            pids.update({f"bg_{c.name}": c.proc.pid for c in background.children})
        if hog is not None:
            pids["hog"] = hog.pid
        sampler = SchedSampler(pids)
        sampler.start()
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
        drops = udp_drops(pids)
    finally:
        if sampler is not None:
            sampler.stop()
        if hog is not None:
            hog.kill()
            hog.wait()
        probe.close()
        graph.stop()
        if background is not None:
            background.stop()
    udp1 = udp_counters()
    first: dict[float, float] = {}  # a re-sent tick counts from its first send
    for w, sim_t in clock:
        first[sim_t] = min(w, first.get(sim_t, w))
    # From the first step on: a reader matched late stalls the first ticks.
    start = min(w for sim_t, w in first.items() if sim_t > 0.0)
    a = sorted((w, sim_t) for sim_t, w in first.items() if w >= start)
    gaps = []
    for i in range(1, len(a)):
        gap = a[i][0] - a[i - 1][0]
        if gap <= args.gap:
            continue
        usage = sampler.window(a[i - 1][0], a[i][0])
        late = [(round(w - a[i - 1][0], 3), t, round(s, 3)) for w, t, s in chain
                if a[i - 1][0] <= w <= a[i][0] + 0.002]
        gaps.append({"wall_gap": round(gap, 3), "sim": round(a[i - 1][1], 3),
                     "at_wall": round(a[i - 1][0] - start, 2), "why": classify(gap, usage),
                     "cpu_wait_ms": {n: [round(c * 1e3), round(w * 1e3)]
                                     for n, (c, w) in usage.items()},
                     "last_hops": late[-6:]})
    waits = sum(len(re.findall(r"waited (first_)?input_wait", c.log()))
                for c in graph.children)
    first_ticks: dict[str, list] = {}
    if waits:  # what the probe saw of the chain's first ticks, and every node's log
        for w, t, s in sorted(chain):
            got = first_ticks.setdefault(t, [])
            if len(got) < 6 and all(s != x[1] for x in got):
                got.append((round(w - start, 3), round(s, 3)))
        keep = args.logs / f"waited_{time.strftime('%H%M%S')}"
        shutil.copytree(args.logs / "measured", keep)
        first_ticks["logs"] = [str(keep)]
    warnings = [f"{c.name}: {line}" for c in graph.children for line in c.log().splitlines()
                if "[WARN]" in line or "[ERROR]" in line]
    dds = (f"LOCALHOST (shared memory), profile {args.profile or 'none'}" if args.shm
           else "SYSTEM_DEFAULT, scripts/fastdds_localhost.xml (UDP)")
    return {"dds": dds, "wall_s": args.seconds, "sim_s": round(a[-1][1] - a[0][1], 3),
            "ticks": len(a), "max_gap_s": round(max((a[i][0] - a[i - 1][0]
                                                    for i in range(1, len(a))), default=0), 3),
            "gaps": gaps, "vmc_input_waits": waits, "first_ticks": first_ticks,
            "warnings": warnings, "events": events,
            "udp_rcvbuf_errors": udp1["RcvbufErrors"] - udp0["RcvbufErrors"],
            "udp_drops_by_process": {n: d for n, d in drops.items() if d}}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=60.0, help="wall time measured [s]")
    ap.add_argument("--joins", action="store_true", help="a process joins and is killed")
    ap.add_argument("--hog", action="store_true", help="busy loop on the last CPU")
    ap.add_argument("--background", action="store_true",
                    help="another lockstep graph running free on another domain")
    ap.add_argument("--repeat", type=int, default=1, help="measured runs, each a new graph")
    ap.add_argument("--input-wait", type=float, default=1.5,
                    help="the VMC's input_wait [s] (test_cpu_hog's value)")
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
    stalled = waited = 0
    worst = 0.0
    for k in range(args.repeat):
        out = run_once(args, harness)
        stalled += bool(out["gaps"])
        waited += bool(out["vmc_input_waits"])
        worst = max(worst, out["max_gap_s"])
        print(json.dumps({"run": k + 1, **out}), flush=True)
    if args.repeat > 1:
        # A VMC input wait that ran out is a stall of at least input_wait, also where the
        # probe's /clock reader was matched too late to see it (the first ticks).
        print(json.dumps({"summary": {"runs": args.repeat, "runs_with_gap": stalled,
                                      "runs_with_vmc_input_wait": waited,
                                      "gap_threshold_s": args.gap, "max_gap_s": worst}}))


if __name__ == "__main__":
    main()
