"""Scenario runner: `scripts/run_scenario.sh SCENARIO.yaml --out DIR [--video]`.

Starts the recorder and the whole graph (sim, estimator, vmc, gait_fsm, planner) with
`ros2 run` in lockstep, each with its installed config/<exe>.yaml and the scenario's
parameters; applies the scenario's events by sim time (/clock; pushes are published up front
with their stamps, so they act at exactly their tick); prints a progress line; stops
everything with SIGINT once the sim reached `duration` (the sim's `stop_after`) and the
recorder has caught up; then analyses the bag (scalf_tools.analyze: DIR/metrics.json, plots),
evaluates the checks (scalf_tools.scenario) into DIR/report.json, optionally renders
DIR/video.mp4 (scalf_tools.scenario_video) and prints a summary table. A scenario without
checks is judged by the run's health: no node died and no fall (unless `allow_fall`).

Exit status: 0 every check passed, 1 a check failed (or, without checks, the robot fell), 2 bad
scenario file or options, 3 the run itself failed (a node died, a timeout, a bag that cannot
be analysed); report.json is always written. The last line printed is the verdict.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from scalf_tools.dds_env import localhost_dds_env
from scalf_tools.scenario import (
    GAITS, Scenario, ScenarioError, check_table, evaluate_checks, installed_config,
    load_scenario, series_from_run)

NODES = (("scalf_sim", "sim"), ("scalf_estimator", "estimator"), ("scalf_gait_fsm", "gait_fsm"),
         ("scalf_planner", "planner"), ("scalf_vmc", "vmc"))  # in start order
TAG = "[scenario]"


class RunError(RuntimeError):
    """The run could not be completed (a node died, a timeout); the message is one line.

    `log` and `tail`: the log file of the node that died and its last lines."""

    def __init__(self, message: str, log: Path | None = None, tail: str = "") -> None:
        super().__init__(message)
        self.log = log
        self.tail = tail


def say(text: str) -> None:
    """A log line of the runner."""
    print(f"{TAG} {text}", flush=True)


# ---------------------------------------------------------------------------- processes
@dataclass
class Child:
    """One `ros2 run` child in its own process group."""

    name: str
    cmd: list[str]
    proc: subprocess.Popen
    log: Path
    stopped: bool = False

    def text(self) -> str:
        """The child's log so far."""
        try:
            return self.log.read_text(errors="replace")
        except OSError:
            return ""

    def alive(self) -> bool:
        """True while the process runs."""
        return self.proc.poll() is None

    def stop(self, grace: float = 6.0) -> str:
        """SIGINT, then SIGTERM, then SIGKILL; returns the signal that ended it ('' if it had
        already exited)."""
        self.stopped = True
        used = ""
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
            if self.proc.poll() is not None:
                break
            try:
                os.killpg(self.proc.pid, sig)
            except ProcessLookupError:
                break
            used = signal.Signals(sig).name
            try:
                self.proc.wait(timeout=wait)
            except subprocess.TimeoutExpired:
                continue
        return used


class Processes:
    """The children of one run."""

    def __init__(self, log_dir: Path, env: dict[str, str]) -> None:
        self.log_dir = log_dir
        self.env = env
        self.children: list[Child] = []
        self.died: list[str] = []   # "name (status rc)" of children that exited on their own

    def start(self, name: str, cmd: list[str]) -> Child:
        """Start `cmd` with its output in log_dir/name.log."""
        log = self.log_dir / f"{name}.log"
        with open(log, "wb") as fh:
            proc = subprocess.Popen(cmd, stdout=fh, stderr=subprocess.STDOUT, env=self.env,
                                    stdin=subprocess.DEVNULL, start_new_session=True)
        child = Child(name, cmd, proc, log)
        self.children.append(child)
        return child

    def dead(self) -> list[Child]:
        """Children that exited without being stopped."""
        return [c for c in self.children if not c.stopped and not c.alive()]

    def stop(self, names: list[str] | None = None) -> list[str]:
        """Stop children (all, last started first); return problems (unclean stops)."""
        problems = []
        for c in reversed(self.children):
            if names is not None and c.name not in names:
                continue
            crashed = not c.stopped and not c.alive()
            sig = c.stop()
            rc = c.proc.returncode
            if crashed and rc != 0:
                problems.append(f"{c.name} exited on its own with status {rc}")
                self.died.append(f"{c.name} (status {rc})")
            elif sig in ("SIGTERM", "SIGKILL"):
                problems.append(f"{c.name} ignored SIGINT (needed {sig})")
            elif "Traceback (most recent call last)" in c.text():
                problems.append(f"{c.name} printed a traceback (see {c.log})")
        return problems


def group_cpu_s(pgids: list[int]) -> dict[int, float]:
    """CPU time (user + system) [s] so far of every process in each process group, from
    /proc (Linux; {} elsewhere). The children run in their own sessions (`start`)."""
    tick = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100
    out = dict.fromkeys(pgids, 0.0)
    try:
        entries = os.listdir("/proc")
    except OSError:
        return {}
    for pid in entries:
        if not pid.isdigit():
            continue
        try:
            with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        pgrp = int(fields[2])  # after ") ": state ppid pgrp ... utime(14) stime(15)
        if pgrp in out:
            out[pgrp] += (int(fields[11]) + int(fields[12])) / tick
    return out


def ros_cmd(pkg: str, exe: str, params: dict[str, Any]) -> list[str]:
    """`ros2 run pkg exe --ros-args --params-file <share>/config/exe.yaml -p k:=v ...`."""
    cmd = ["ros2", "run", pkg, exe, "--ros-args"]
    cfg = installed_config(pkg, exe)
    if cfg is not None:
        cmd += ["--params-file", str(cfg)]
    for k, v in params.items():
        if isinstance(v, bool):
            v = "true" if v else "false"
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def wait_until(pred: Any, timeout: float, what: str, procs: Processes,
               spin: Any = None) -> None:
    """Poll `pred` (spinning `spin` if given); RunError on timeout or a dead child."""
    deadline = time.monotonic() + timeout
    while not pred():
        dead = procs.dead()
        if dead:
            raise _died(dead[0], f"while waiting for {what}")
        if time.monotonic() > deadline:
            raise RunError(f"timed out after {timeout:.0f} s waiting for {what}")
        if spin is not None:
            spin(0.05)
        else:
            time.sleep(0.05)


def _tail(text: str, n: int = 15) -> str:
    return "\n".join(text.rstrip().splitlines()[-n:])


def _died(child: Child, when: str) -> RunError:
    """The RunError of a child that exited on its own."""
    return RunError(f"{child.name} exited {when} (status {child.proc.returncode}; log "
                    f"{child.log})", child.log, _tail(child.text()))


# ---------------------------------------------------------------------------- operator
class Operator:
    """The runner's rclpy node: /clock and /record/progress in; events out."""

    def __init__(self, domain_id: int) -> None:
        import rclpy
        from geometry_msgs.msg import Twist, WrenchStamped
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from std_srvs.srv import Trigger

        from scalf_msgs.msg import GaitRequest

        self.rclpy = rclpy
        os.environ.update(localhost_dds_env(os.environ))  # as the graph's nodes (run_graph)
        self.ctx = rclpy.Context()
        rclpy.init(context=self.ctx, domain_id=domain_id)
        self.node = rclpy.create_node("scenario_runner", context=self.ctx)
        try:  # /clock comes every tick: per-event Python overhead matters (2 cores)
            from rclpy.experimental import EventsExecutor
            self.executor = EventsExecutor(context=self.ctx)
        except ImportError:  # pragma: no cover - older rclpy
            from rclpy.executors import SingleThreadedExecutor
            self.executor = SingleThreadedExecutor(context=self.ctx)
        self.executor.add_node(self.node)
        from rclpy.task import Future
        self.never = Future()
        qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
        self.Twist, self.WrenchStamped, self.GaitRequest = Twist, WrenchStamped, GaitRequest
        self.Trigger = Trigger
        self.pub_gait = self.node.create_publisher(GaitRequest, "/gait_request", qos)
        self.pub_cmd = self.node.create_publisher(Twist, "/cmd_vel", qos)
        self.pub_push = self.node.create_publisher(WrenchStamped, "/disturbance", qos)
        self.release = self.node.create_client(Trigger, "/sim/release_pendulum")
        self.sim_ns = -1
        self.rec_ns = -1
        self.node.create_subscription(Clock, "/clock", self._on_clock, qos)
        self.node.create_subscription(Clock, "/record/progress", self._on_progress, qos)
        self.pending: list[Any] = []

    def _on_clock(self, msg: Any) -> None:
        self.sim_ns = max(self.sim_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _on_progress(self, msg: Any) -> None:
        self.rec_ns = max(self.rec_ns, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def spin(self, timeout: float) -> None:
        """Process callbacks for `timeout` s (natively: no Python per spin of an event)."""
        self.executor.spin_until_future_complete(self.never, timeout_sec=timeout)

    @property
    def sim_time(self) -> float:
        """Newest /clock [s] (-1 before the first)."""
        return self.sim_ns * 1e-9 if self.sim_ns >= 0 else -1.0

    def _stamp(self, header: Any, t: float) -> None:
        ns = int(round(t * 1e9))
        header.stamp.sec, header.stamp.nanosec = divmod(ns, 1_000_000_000)

    def gait(self, name: str, t: float) -> None:
        """Publish a /gait_request."""
        m = self.GaitRequest()
        m.gait = GAITS[name]
        self._stamp(m.header, t)
        self.pub_gait.publish(m)

    def cmd(self, v: tuple[float, float, float]) -> None:
        """Publish a /cmd_vel."""
        m = self.Twist()
        m.linear.x, m.linear.y, m.angular.z = (float(x) for x in v)
        self.pub_cmd.publish(m)

    def push(self, t: float, push: Any) -> None:
        """Publish a /disturbance stamped t (the sim applies it from that tick)."""
        m = self.WrenchStamped()
        self._stamp(m.header, t)
        m.header.frame_id = "odom"
        f, q = m.wrench.force, m.wrench.torque
        f.x, f.y, f.z = push.force
        q.x, q.y, q.z = push.torque
        self.pub_push.publish(m)

    def release_pendulum(self) -> Any:
        """Call /sim/release_pendulum (asynchronously); returns the future."""
        fut = self.release.call_async(self.Trigger.Request())
        self.pending.append(fut)
        return fut

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        try:
            self.node.destroy_node()
        finally:
            self.rclpy.try_shutdown(context=self.ctx)


# ---------------------------------------------------------------------------- the run
def _progress(sc: Scenario, t: float, wall0: float, done: int, final: bool = False) -> None:
    wall = time.monotonic() - wall0
    rtf = t / wall if wall > 1.0 else 0.0
    nxt = sc.events[done].describe() if done < len(sc.events) else "-"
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
        rec = procs.start("record", ros_cmd("scalf_tools", "record", {"output": str(bag)}))
        wait_until(lambda: "recording to" in rec.text(), 60.0, "the recorder", procs)
        op = Operator(domain_id)
        # The sim first: it re-sends tick 0 until the first command (and the estimator passes
        # re-sent ticks on), so the recorder sees the run from tick 0; the VMC last, it
        # closes the loop once the recorder also follows the controllers' topics.
        sim_params = sc.sim_params()
        sim_params.setdefault("command_timeout", 5.0)
        sim = procs.start("sim", ros_cmd("scalf_sim", "sim", sim_params))
        sim_topics = ("/clock", "/joint_states", "/imu", "/foot_contacts", "/ground_truth/odom")
        wait_until(lambda: all(f"receiving {t}" in rec.text() for t in sim_topics), 120.0,
                   "the recorder to receive the sim's topics", procs, op.spin)
        for pkg, exe in NODES[1:4]:
            procs.start(exe, ros_cmd(pkg, exe, sc.params.get(exe, {})))
        # The recorder subscribes to a topic once it has a publisher: ours (the runner's) and
        # the controllers' are up now; the VMC's (/joint_commands, /torso_wrench,
        # /force_distribution) appear with it, so their first few ticks may be missed.
        need = [f"subscribed {t}" for t in ("/cmd_vel", "/gait_request", "/disturbance")]
        need += [f"receiving {t}" for t in ("/torso_state",)]
        need += [f"matched {t}" for t in ("/gait_state", "/leg_targets")]
        wait_until(lambda: all(n in rec.text() for n in need), 120.0,
                   "the controllers and the recorder's subscriptions", procs, op.spin)
        wait_until(lambda: (op.pub_gait.get_subscription_count() >= 2
                            and op.pub_cmd.get_subscription_count() >= 2
                            and op.pub_push.get_subscription_count() >= 2), 60.0,
                   "the gait FSM, the sim and the recorder to match the runner", procs, op.spin)
        for e in sc.events:
            if e.action == "push":
                op.push(e.t, e.value)
                facts["events"].append({"t": e.t, "what": e.describe(), "published_at": 0.0})
        pkg, exe = NODES[4]
        facts["vmc_restarts"] = 0
        for attempt in range(4):
            vmc = procs.start(exe if attempt == 0 else f"{exe}-{attempt}",
                              ros_cmd(pkg, exe, sc.params.get(exe, {})))
            try:
                wait_until(lambda: "first command received" in sim.text(), 30.0,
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
        timed = [e for e in sc.events if e.action != "push"]
        next_print = 0.0
        deadline = run_wall0 + timeout
        while op.sim_time < sc.duration - 1e-9:
            op.spin(0.02)
            t = op.sim_time
            while done < len(timed) and t >= timed[done].t - 1e-9:
                e = timed[done]
                if e.action == "gait":
                    op.gait(e.value, t)
                elif e.action == "cmd_vel":
                    op.cmd(e.value)
                else:
                    op.release_pendulum()
                facts["events"].append({"t": e.t, "what": e.describe(), "published_at": t})
                done += 1
            if t >= next_print:
                _progress(sc, max(t, 0.0), run_wall0, done)
                next_print = t + progress_period
            dead = procs.dead()
            if dead:
                raise _died(dead[0], "during the run")
            if time.monotonic() > deadline:
                raise RunError(f"timed out: {timeout:.0f} s wall for {sc.duration:g} s sim "
                               f"(reached {t:.2f} s)")
        _progress(sc, op.sim_time, run_wall0, done, final=True)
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
        if op is not None:
            op.close()
        facts["total_wall_s"] = time.monotonic() - wall0
        closed = [ln for ln in (out / "logs" / "record.log").read_text(errors="replace")
                  .splitlines() if ln.startswith("[record] closed")] \
            if (out / "logs" / "record.log").exists() else []
        facts["recorder"] = closed[0] if closed else "the recorder did not report a closed bag"
    return facts


# ---------------------------------------------------------------------------- report
def analyse(sc: Scenario, out: Path, plots: bool) -> tuple[dict[str, Any], list[Any]]:
    """Metrics (DIR/metrics.json, plots) and check results of the bag DIR/bag."""
    from scalf_tools import analyze as an
    from scalf_tools.bagio import open_bag

    with open_bag(out / "bag", quiet=True) as bag:
        run = an.load_run(bag)
        report: dict[str, Any] = {
            "bag": {"path": str(out / "bag"), "salvaged": bag.salvaged,
                    "problems": bag.problems, "start_s": bag.start_time * 1e-9,
                    "end_s": bag.end_time * 1e-9, "topics": run.topics}}
        report.update(an.compute_metrics(run))
        if plots:
            report["plots"], report["plot_null_reasons"] = an.make_plots(run, out)
            try:
                from scalf_tools.scenario_plot import plot_scenario

                report["plots"]["scenario"] = plot_scenario(run, sc, out)
            except Exception as exc:  # noqa: BLE001 - the checks matter more than a plot
                report["plot_null_reasons"]["scenario"] = f"failed: {exc}"
        series = series_from_run(run)
        report["first_pose_s"] = float(series.t[0])
    (out / "metrics.json").write_text(json.dumps(report, indent=2, default=an._json_default),
                                      encoding="utf-8")
    return report, evaluate_checks(series, sc)


def scenario_dict(sc: Scenario) -> dict[str, Any]:
    """The scenario as run (for the report)."""
    return {"name": sc.name, "file": sc.source, "description": sc.description,
            "paper": sc.paper, "world": sc.world, "world_params": sc.world_params,
            "duration_s": sc.duration, "params": sc.params,
            "events": [{"t": e.t, "action": e.action, "what": e.describe()}
                       for e in sc.events]}


def main(argv: list[str] | None = None) -> None:
    """CLI entry point."""
    ap = argparse.ArgumentParser(prog="run_scenario.sh", description=__doc__.split("\n")[0])
    ap.add_argument("scenario", help="scenario YAML file (docs/scenarios.md)")
    ap.add_argument("--out", required=True, help="output directory (its bag/ is replaced)")
    ap.add_argument("--video", action="store_true", help="also render DIR/video.mp4")
    ap.add_argument("--domain", type=int, help="ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, "
                    "else 50 + pid % 50)")
    ap.add_argument("--timeout", type=float, help="wall-time limit of the run [s] (default "
                    "60 + 15 x duration)")
    ap.add_argument("--no-plots", action="store_true", help="metrics and checks only")
    ap.add_argument("--progress", type=float, default=1.0,
                    help="progress line period [s sim] (default 1)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario)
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
        f"{len(sc.events)} events, {len(sc.checks)} checks; output {out}")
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


def _one_line(text: str) -> str:
    return "; ".join(part.strip() for part in str(text).splitlines() if part.strip())


def run_health(sc: Scenario, metrics: dict[str, Any], run_error: str) -> dict[str, Any]:
    """Verdict of a run without checks: the run completed (no node died: `run_error` empty)
    and no fall (the falls metric of scalf_tools.analyze) unless the scenario allows falls."""
    falls = ((metrics.get("metrics") or {}).get("falls") or {}).get("count")
    ok = not run_error and falls is not None and (falls == 0 or sc.allow_fall)
    return {"passed": ok, "run_error": run_error, "falls": falls, "allow_fall": sc.allow_fall}


def health_line(h: dict[str, Any]) -> str:
    """The line that stands for the check table of a scenario without checks."""
    run = "the run failed" if h["run_error"] else "no node died"
    falls = "n/a" if h["falls"] is None else h["falls"]
    return (f"no checks: verdict from run health: {run}, falls {falls}"
            f"{' (allowed)' if h['allow_fall'] else ''}  {'PASS' if h['passed'] else 'FAIL'}")


def finish(sc: Scenario, out: Path, facts: dict[str, Any], run_error: str = "",
           plots: bool = True, video: bool = False, t0: float | None = None) -> int:
    """Analyse DIR/bag, judge the run, write DIR/report.json and print the tables and, last,
    one verdict line; return the exit status (module docstring)."""
    from scalf_tools.bagio import BagError

    t0 = time.monotonic() if t0 is None else t0
    if not run_error and facts.get("died"):
        run_error = f"a node exited on its own before it was stopped: {', '.join(facts['died'])}"
    report: dict[str, Any] = {"scenario": scenario_dict(sc), "run": dict(facts, error=run_error),
                              "passed": False}
    report["run"].setdefault("problems", [])

    def failed(reason: str) -> int:
        """No analysis: the report so far and the one line of why."""
        (out / "report.json").write_text(json.dumps(report, indent=2, default=_jd),
                                         encoding="utf-8")
        for p in report["run"]["problems"]:
            say(f"problem: {p}")
        say(f"report {out / 'report.json'}; logs {out / 'logs'}")
        say(f"{sc.name}: RUN FAILED: {reason}")
        return 3

    if not (out / "bag" / "metadata.yaml").exists():
        report["analysis_error"] = "no bag was written"
        return failed(run_error or "no bag was written")
    say("analysing the bag")
    try:
        metrics, checks = analyse(sc, out, plots)
    except (BagError, OSError, ValueError) as exc:
        report["analysis_error"] = _one_line(exc)
        return failed(run_error or f"cannot analyse the bag {out / 'bag'}: {_one_line(exc)}")
    report["metrics"] = metrics.get("metrics")
    if metrics["first_pose_s"] > 0.05:
        report["run"]["problems"].append(
            f"the bag starts at {metrics['first_pose_s']:.3f} s: the recorder missed the start")
    report["plots"] = metrics.get("plots", {})
    report["checks"] = [c.as_dict() for c in checks]
    if checks:
        report["verdict"] = "checks"
        ok = all(c.passed for c in checks)
    else:
        report["verdict"] = "run health"
        report["health"] = run_health(sc, metrics, run_error)
        ok = report["health"]["passed"]
    report["passed"] = ok and not run_error
    if video:
        from scalf_tools.scenario_video import render_video

        path, note = render_video(sc, out / "bag", out / "video.mp4")
        report["video"], report["video_note"] = path, note
        say(f"video: {path}" if path else f"no video: {note}")
    report["run"]["analysis_wall_s"] = time.monotonic() - t0 - facts.get("total_wall_s", 0.0)
    (out / "report.json").write_text(json.dumps(report, indent=2, default=_jd),
                                     encoding="utf-8")
    for p in report["run"]["problems"]:
        say(f"problem: {p}")
    print(segment_table(report.get("metrics") or {}), flush=True)
    if checks:
        print(check_table(checks), flush=True)
        counts = f"{sum(c.passed for c in checks)}/{len(checks)} checks"
    else:
        print(health_line(report["health"]), flush=True)
        counts = "no checks: verdict from run health"
    say(f"report {out / 'report.json'}; bag {out / 'bag'}; plots {out}/*.png; logs {out / 'logs'}")
    if run_error:
        say(f"{sc.name}: RUN FAILED: {run_error}")
        return 3
    say(f"{sc.name}: {'PASSED' if ok else 'FAILED'} ({counts})")
    return 0 if ok else 1


def segment_table(metrics: dict[str, Any]) -> str:
    """Per segment of constant command and gait: times, gait, command, mean speeds."""
    segs = ((metrics.get("segments") or {}).get("segments")) or []
    rows = [("from [s]", "to [s]", "gait", "cmd vx", "mean vx", "mean vy", "path [m]")]
    for g in segs:
        if g["t_end"] - g["t_start"] < 0.2:
            continue   # the FSM's rate limiter: a new segment every tick of a ramp
        rows.append((f"{g['t_start']:.1f}", f"{g['t_end']:.1f}", g.get("gait", ""),
                     f"{g.get('command', {}).get('vx', 0.0):.2f}", f"{g['mean_vx_mps']:.2f}",
                     f"{g['mean_vy_mps']:.2f}", f"{g['path_length_m']:.1f}"))
    w = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(c.rjust(w[i]) if i != 2 else c.ljust(w[i])
                               for i, c in enumerate(r)) for r in rows)


def _jd(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


if __name__ == "__main__":
    main()
