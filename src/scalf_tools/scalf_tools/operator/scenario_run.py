"""Scenario runner: `scripts/run_scenario.sh SCENARIO.yaml --out DIR [--video]`.

Starts the recorder and the whole graph (sim, state_publisher, estimator, vmc, gait_fsm,
planner) with `ros2 run` in lockstep, each with its installed config/<exe>.yaml and the
scenario's parameters; applies the scenario's events by sim time (/clock; pushes are
published up front with their stamps, so they act at exactly their tick); prints a progress
line; stops everything with SIGINT once the sim reached `duration` (the sim's `stop_after`)
and the recorder has caught up; then `scenario_report` analyses the bag
(scalf_tools.evaluation: DIR/metrics.json, plots), evaluates the checks
(scalf_tools.evaluation.checks) into DIR/report.json, optionally renders DIR/video.mp4
(scalf_tools.evaluation.scenario_video) and prints a summary table. A scenario without
checks is judged by the run's health: no node died and no fall (unless `allow_fall`).

Exit status: 0 every check passed, 1 a check failed (or, without checks, the robot fell), 2 bad
scenario file or options, 3 the run itself failed (a node died, a timeout, a bag that cannot
be analysed); report.json is always written. The last line printed is the verdict.
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from scalf_tools.bag.recorder_status import missing, reached
from scalf_tools.dds_env import localhost_dds_env
from scalf_tools.graph import CONTROL_GRAPH, node
from scalf_tools.operator.processes import (TAG, Processes, RunError, _died, group_cpu_s, ros_cmd,
                                            say, wait_until)
from scalf_tools.operator.ros_operator import Operator
from scalf_tools.operator.scenario_report import finish
from scalf_tools.scenario.model import Scenario
from scalf_tools.scenario.parse import add_profile_argument, load_scenario
from scalf_tools.scenario.validate import ScenarioError



def _progress(sc: Scenario, t: float, wall0: float, nxt: str, final: bool = False) -> None:
    wall = time.monotonic() - wall0
    rtf = t / wall if wall > 1.0 else 0.0
    line = (f"{TAG} sim {t:6.1f} / {sc.duration:.1f} s ({100 * t / sc.duration:3.0f} %)  "
            f"wall {wall:5.0f} s  x{rtf:.2f} real time  next event: {nxt}")
    if sys.stdout.isatty() and not final:
        print("\r" + line.ljust(110), end="", flush=True)
    else:
        print(line, flush=True)


def run_graph(sc: Scenario, out: Path, domain_id: int, timeout: float,
              progress_period: float) -> dict[str, Any]:
    """Start everything, apply the events, stop; return run facts. Raises RunError."""
    env = localhost_dds_env(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain_id), PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")
    logs = out / "logs"
    logs.mkdir(parents=True, exist_ok=True)
    procs = Processes(logs, env)
    bag = out / "bag"
    facts: dict[str, Any] = {"domain_id": domain_id, "events": [], "problems": []}
    op: Operator | None = None
    wall0 = time.monotonic()
    try:
        # Every node but the VMC at once: the sim re-sends tick 0 until the first command
        # (and the estimator passes re-sent ticks on), so the recorder sees the run from tick
        # 0 however the start-ups interleave; the VMC last, it closes the loop once the
        # recorder follows every topic. The state publisher (/robot_description, /tf_static,
        # /tf) is not a controller: it makes the bag show the robot in Foxglove and RViz
        # (docs/foxglove.md).
        procs.start("record", ros_cmd(node("record").package, "record", {"output": str(bag)}))
        op = Operator(domain_id)
        watch = op.watch_pose(sc)   # `when` events: /odom, subscribed before the graph starts
        sim_params = sc.sim_params()
        sim_params.setdefault("command_timeout", 5.0)
        procs.start("sim", ros_cmd(node("sim").package, "sim", sim_params))
        procs.start("state_publisher", ros_cmd(node("state_publisher").package,
                                               "state_publisher", {}))
        for n in CONTROL_GRAPH:
            if n.name != "sim" and not n.closes_loop:
                procs.start(n.name, ros_cmd(n.package, n.name, sc.params.get(n.name, {}),
                                                   sc.profile))
        # The recorder subscribes to a topic once it has a publisher: the sim's, the state
        # publisher's, ours (the runner's) and the controllers' are up now; the VMC's
        # (/joint_commands, /torso_wrench, /force_distribution) appear with it; its first
        # command waits until its publishers are matched with every subscriber it sees
        # (start_settle), the recorder's too.
        need = {t: "receiving" for t in ("/clock", "/joint_states", "/imu", "/foot_contacts",
                                         "/ground_truth/odom", "/robot_description",
                                         "/tf_static", "/torso_state")}
        need.update({t: "subscribed" for t in ("/cmd_vel", "/gait_request", "/disturbance")})
        need.update({t: "matched" for t in ("/tf", "/gait_state", "/leg_targets")})
        wait_until(lambda: reached(op.rec_topics, need), 120.0,
                   "the recorder to follow the sim, the state publisher and the controllers",
                   procs, op.spin, lambda: "; ".join(missing(op.rec_topics, need)))
        wait_until(lambda: (op.pub_gait.get_subscription_count() >= 2
                            and op.pub_cmd.get_subscription_count() >= 2
                            and op.pub_push.get_subscription_count() >= 2), 60.0,
                   "the gait FSM, the sim and the recorder to match the runner", procs, op.spin)
        if watch is not None:
            wait_until(lambda: op.odom_sub.get_publisher_count() >= 1, 60.0,
                       "the runner's /odom subscription to match the estimator", procs, op.spin)
        for e in sc.events:
            if e.action == "push":
                op.push(e.t, e.value)
                facts["events"].append({"t": e.t, "what": e.describe(), "published_at": 0.0})
        (last,) = [n for n in CONTROL_GRAPH if n.closes_loop]
        pkg, exe = last.package, last.name
        facts["vmc_restarts"] = 0
        for attempt in range(4):
            vmc = procs.start(exe if attempt == 0 else f"{exe}-{attempt}",
                              ros_cmd(pkg, exe, sc.params.get(exe, {}), sc.profile))
            try:
                # the sim re-sends tick 0 until the first command; then /clock moves on
                wait_until(lambda: op.sim_ns > 0, 30.0,
                           "the sim to step (first command)", procs, op.spin)
                break
            except RunError:
                if attempt == 3 or "timed out" not in str(sys.exc_info()[1]):
                    raise
            # The VMC answers tick 0 once; if the sim's subscription matched its publisher
            # only after that, both wait for ever. A new VMC answers the re-sent tick 0.
            say(f"the sim got no command from the VMC within 30 s: restarting the VMC "
                f"(attempt {attempt + 2})")
            vmc.stop()
            facts["vmc_restarts"] += 1
        if any(e.action == "release_pendulum" for e in sc.events):
            wait_until(lambda: op.release.service_is_ready(), 60.0,
                       "the /sim/release_pendulum service", procs, op.spin)
        say(f"running: {sc.name}, {sc.duration:g} s of sim time in lockstep "
            f"(ROS_DOMAIN_ID={domain_id}, logs in {logs})")
        run_wall0 = time.monotonic()
        pgids = {c.name: c.proc.pid for c in procs.children if c.alive()}
        cpu0, own0 = group_cpu_s(list(pgids.values())), sum(os.times()[:2])
        done = 0
        timed = [e for e in sc.events if e.action != "push" and e.t is not None]

        def upcoming() -> str:
            """The next timed event, then the `when` events still waiting."""
            waiting = [sc.events[i].describe() for i in watch.triggers.pending()] \
                if watch is not None else []
            nxt = [timed[done].describe()] if done < len(timed) else []
            return ", ".join(nxt + [f"{w} (when)" for w in waiting]) or "-"
        next_print = 0.0
        deadline = run_wall0 + timeout
        while op.sim_time < sc.duration - 1e-9:
            op.spin(0.02)
            t = op.sim_time
            while done < len(timed) and t >= timed[done].t - 1e-9:
                e = timed[done]
                op.apply(e, t)
                facts["events"].append({"t": e.t, "what": e.describe(), "published_at": t})
                done += 1
            if t >= next_print:
                _progress(sc, max(t, 0.0), run_wall0, upcoming())
                next_print = t + progress_period
            dead = procs.dead()
            if dead:
                raise _died(dead[0], "during the run")
            if time.monotonic() > deadline:
                raise RunError(f"timed out: {timeout:.0f} s wall for {sc.duration:g} s sim "
                               f"(reached {t:.2f} s)")
        _progress(sc, op.sim_time, run_wall0, upcoming(), final=True)
        facts["run_wall_s"] = time.monotonic() - run_wall0
        facts["sim_s"] = op.sim_time
        facts["real_time_factor"] = facts["sim_s"] / max(facts["run_wall_s"], 1e-9)
        cpu1 = group_cpu_s(list(pgids.values()))
        facts["cpu_s"] = {name: round(cpu1.get(pg, 0.0) - cpu0.get(pg, 0.0), 2)
                          for name, pg in pgids.items()}
        facts["cpu_s"]["runner"] = round(sum(os.times()[:2]) - own0, 2)
        for fut in op.pending:
            wait_until(lambda: fut.done(), 10.0, "the release_pendulum answer", procs, op.spin)
            r = fut.result()
            if not r.success:
                facts["problems"].append(f"release_pendulum failed: {r.message}")
        end_ns = sim_ns = op.sim_ns
        wait_until(lambda: op.rec_ns >= end_ns, 60.0, "the recorder to catch up", procs, op.spin)
        facts["sim_ns_end"] = sim_ns
    finally:
        if sys.stdout.isatty():
            print(flush=True)
        problems = procs.stop([c.name for c in procs.children if c.name != "record"])
        problems += procs.stop(["record"])
        facts["problems"] += problems
        facts["died"] = list(procs.died)
        if op is not None and op.watch is not None:   # the `when` events: fired, or not
            facts["events"] = sorted(facts["events"] + op.watch.fired,
                                     key=lambda e: e["published_at"])
            facts["unfired_events"] = op.watch.unfired()
        if op is not None:
            op.close()
        facts["total_wall_s"] = time.monotonic() - wall0
        closed = [ln for ln in (out / "logs" / "record.log").read_text(errors="replace")
                  .splitlines() if ln.startswith("[record] closed")] \
            if (out / "logs" / "record.log").exists() else []
        facts["recorder"] = closed[0] if closed else "the recorder did not report a closed bag"
    return facts


def main(argv: list[str] | None = None) -> None:
    """CLI entry point."""
    ap = argparse.ArgumentParser(prog="run_scenario.sh", description=__doc__.split("\n")[0])
    ap.add_argument("scenario", help="scenario YAML file (docs/scenarios.md)")
    ap.add_argument("--out", required=True, help="output directory (its bag/ is replaced)")
    ap.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    ap.add_argument("--domain", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, "
                    "else 50 + pid %% 50)")
    ap.add_argument("--timeout", type=float, help="wall-time limit of the run [s] (default "
                    "60 + 15 x duration)")
    ap.add_argument("--no-plots", action="store_true", help="metrics and checks only")
    add_profile_argument(ap)
    ap.add_argument("--seed", type=int, help="the sim's seed (sensor noise, drawn payload "
                    "and friction; default: the sim node's)")
    ap.add_argument("--progress", type=float, default=1.0,
                    help="progress line period [s sim] (default 1)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, profile=args.profile)
        if args.seed is not None:
            sc.seed = args.seed
    except ScenarioError as exc:
        print(f"run_scenario: {exc}", file=sys.stderr)
        sys.exit(2)
    out = Path(args.out)
    domain = args.domain if args.domain is not None else int(
        os.environ.get("ROS_DOMAIN_ID", 50 + os.getpid() % 50))
    if not 0 <= domain <= 232:
        print(f"run_scenario: --domain {domain} is not a valid ROS_DOMAIN_ID", file=sys.stderr)
        sys.exit(2)
    out.mkdir(parents=True, exist_ok=True)
    for stale in ("bag", "logs", "report.json", "metrics.json", "video.mp4"):
        p = out / stale
        if p.is_dir():
            shutil.rmtree(p)
        elif p.exists():
            p.unlink()
    timeout = args.timeout or 60.0 + 15.0 * sc.duration
    say(f"{sc.name}: world {sc.world} {sc.world_params or ''}, {sc.duration:g} s, "
        f"{len(sc.events)} events, {len(sc.checks)} checks, profile {sc.profile}"
        f"{'' if sc.seed is None else f', seed {sc.seed}'}; output {out}")
    stop = {"sig": None}

    def on_signal(sig: int, _frame: Any) -> None:
        stop["sig"] = sig
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, on_signal)
    run_error = ""
    facts: dict[str, Any] = {}
    t0 = time.monotonic()
    try:
        facts = run_graph(sc, out, domain, timeout, args.progress)
    except RunError as exc:
        run_error = str(exc)
        if exc.tail:
            say(f"end of {exc.log}:")
            print("\n".join(f"    {ln}" for ln in exc.tail.splitlines()), flush=True)
    except KeyboardInterrupt:
        run_error = "interrupted"
    sys.exit(finish(sc, out, facts, run_error, plots=not args.no_plots, video=args.video,
                    t0=t0))



if __name__ == "__main__":
    main()

