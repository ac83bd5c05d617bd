"""The benchmark suite behind scripts/bench.sh: run every measurement, print a table, and
write docs/benchmarks.md (issue 12). A measurement, not a test: it exits 0 whenever it could
measure, and 1 when a run could not be measured.

    python scripts/bench.py [--out DIR] [--doc FILE] [--quick] [--no-profile]
                            [--skip lockstep,realtime,qp,inprocess,profile]

1. Lockstep: the full graph (every node its own process, over DDS, with the recorder, as
   scripts/run_scenario.sh runs it) for 20 s of trot at 1 m/s and for a flying trot (20 s
   from the request at 6 s, 3.2 m/s), at 250, 500 and 1000 Hz control with 1 kHz physics
   (1 kHz control: 1 kHz physics, one step per tick). Real-time factor = sim time / wall
   time of the run; per-node CPU = CPU seconds of the node's process group in that window
   (% of one core); the control-loop latencies come from the bag's DDS timestamps.
2. Realtime: scripts/bench_realtime.sh (the graph from scripts/bringup.sh, 30 s of trot)
   at 500, 250, 200 and 100 Hz: missed deadlines and the sensor -> command round trip.
3. QP: scripts/bench_qp.py: the VMC's ProxSuite code path against DAQP and quadprog on the
   same recorded problems, in one process.
4. The in-process harness (the same cores without ROS): scripts/bench_inprocess.py.
5. Profile: the 500 Hz trot again with SCALF_PROFILE (a CPU-time cProfile per node),
   summarised per node by where the time goes.
`--quick` runs only 500 Hz and 10 s (to try the script).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import pstats
import re
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from scalf_tools.graph import CONTROL_GRAPH, TOOL_NODES, control_names

ROOT = Path(__file__).resolve().parent.parent
NODES = tuple(n.name for n in CONTROL_GRAPH + TOOL_NODES) + ("runner",)  # CPU columns
TARGETS = {"lockstep_rtf_500": 2.0, "qp_median_us": 15.0, "qp_p99_us": 50.0,
           "inprocess_rtf": 20.0, "realtime_missed_percent": 1.0}


def say(text: str) -> None:
    """One progress line."""
    print(f"[bench] {text}", flush=True)


def run(cmd: list[str], log: Path, env: dict[str, str] | None = None,
        timeout: float = 3600.0) -> tuple[int, str]:
    """Run `cmd`, its output to `log`; (status, output)."""
    log.parent.mkdir(parents=True, exist_ok=True)
    try:
        proc = subprocess.run(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                              env=env, timeout=timeout, text=True, check=False)
        out, rc = proc.stdout, proc.returncode
    except subprocess.TimeoutExpired as exc:
        out = (exc.stdout or b"").decode(errors="replace") if isinstance(exc.stdout, bytes) \
            else (exc.stdout or "")
        rc = 124
    log.write_text(out)
    return rc, out


# ------------------------------------------------------------------------------ lockstep
def scenario_yaml(gait: str, rate: int, seconds: float) -> str:
    """A bench scenario: `seconds` of trot at 1 m/s, or of flying trot at 3.2 m/s after a
    request at 6 s, at `rate` Hz control."""
    physics = max(1000, rate)
    ctl = f"{{control_rate: {float(rate)}}}"
    params = (f"params:\n  sim: {{control_rate: {float(rate)}, physics_rate: {float(physics)}}}"
              f"\n  estimator: {ctl}\n  vmc: {ctl}\n  gait_fsm: {ctl}\n")
    if gait == "trot":
        events = ["{t: 0.5, gait: trot}", "{t: 1.0, cmd_vel: {vx: 1.0}}"]
        duration = seconds
        checks = ["no_fall: true", f"gait_at: {{limit: trot, t: {duration - 0.5}}}"]
    else:
        events = ["{t: 0.5, gait: trot}", "{t: 1.0, cmd_vel: {vx: 1.0}}",
                  "{t: 3.0, cmd_vel: {vx: 2.0}}", "{t: 6.0, gait: flying_trot}",
                  "{t: 9.0, cmd_vel: {vx: 3.2}}"]
        duration = 6.0 + seconds
        checks = ["no_fall: true", f"gait_at: {{limit: flying_trot, t: {duration - 0.5}}}",
                  f"min_flight_phases: {{limit: 5, from: 10.0, to: {duration}}}"]
    lines = [f"name: bench_{gait}_{rate}hz",
             f"description: issue-12 benchmark, {gait} at {rate} Hz control",
             "world: flat", f"duration: {duration}", "events:"]
    lines += [f"  - {e}" for e in events]
    lines += ["checks:"] + [f"  {c}" for c in checks]
    return "\n".join(lines) + "\n" + params


def lockstep(out: Path, rates: list[int], seconds: float, env: dict[str, str],
             tag: str = "", gaits: tuple[str, ...] = ("trot", "flying_trot")
             ) -> list[dict[str, Any]]:
    """Every gait x rate on the full graph; one result dict each."""
    rows = []
    for gait in gaits:
        for rate in rates:
            name = f"{gait}_{rate}hz{tag}"
            d = out / "lockstep" / name
            d.mkdir(parents=True, exist_ok=True)
            sc = d / "scenario.yaml"
            sc.write_text(scenario_yaml(gait, rate, seconds))
            load0 = os.getloadavg()[0]
            say(f"lockstep {gait} at {rate} Hz ({name}) ...")
            rc, _ = run([sys.executable, "-m", "scalf_tools.operator.scenario_run", str(sc),
                         "--out", str(d / "run"), "--no-plots", "--progress", "5"],
                        d / "run.log", env)
            row: dict[str, Any] = {"gait": gait, "rate_hz": rate, "status": rc,
                                   "load_start": round(load0, 2),
                                   "load_end": round(os.getloadavg()[0], 2)}
            rep_file = d / "run" / "report.json"
            if rep_file.exists():
                rep = json.loads(rep_file.read_text())
                r, m = rep["run"], rep.get("metrics", {})
                wall = r.get("run_wall_s", 0.0)
                row.update(rtf=r.get("real_time_factor"), sim_s=r.get("sim_s"), wall_s=wall,
                           passed=rep.get("passed"),
                           cpu_percent={k: round(100.0 * v / wall, 1)
                                        for k, v in r.get("cpu_s", {}).items()} if wall else {},
                           checks={c["name"]: c["passed"] for c in rep.get("checks", [])})
                lat = m.get("control_loop_latency", {})
                for key in ("joint_states_to_joint_commands_ms", "tick_wall_period_ms"):
                    if isinstance(lat.get(key), dict):
                        row[key] = {"median": lat[key]["median"], "p99": lat[key]["p99"]}
                qp = m.get("qp_solve_time", {}).get("solve_time_us")
                if isinstance(qp, dict):
                    row["qp_in_run_us"] = {"median": qp["median"], "p99": qp["p99"]}
            rows.append(row)
            say(f"  rtf {row.get('rtf', float('nan')):.3f}, status {rc}, checks "
                f"{'passed' if row.get('passed') else 'FAILED'}, load {load0:.2f}")
    return rows


# ------------------------------------------------------------------------------ realtime
def realtime(out: Path, rates: list[int], seconds: float, env: dict[str, str]
             ) -> list[dict[str, Any]]:
    """scripts/bench_realtime.sh per rate."""
    d = out / "realtime"
    say(f"realtime at {rates} Hz, {seconds:g} s each ...")
    run(["bash", str(ROOT / "scripts" / "bench_realtime.sh"), "--rates",
         " ".join(str(r) for r in rates), "--duration", str(seconds), "--out", str(d)],
        out / "realtime.log", env)
    rows = []
    for rate in rates:
        f = d / str(rate) / "result.json"
        row: dict[str, Any] = {"rate_hz": rate}
        if f.exists():
            row.update(json.loads(f.read_text()))
        rows.append(row)
        say(f"  {rate} Hz: missed {row.get('missed_percent', 'n/a')} %")
    return rows


# ------------------------------------------------------------------------------ qp, harness
def qp(out: Path, env: dict[str, str]) -> dict[str, Any]:
    """scripts/bench_qp.py."""
    say("QP: ProxSuite (the VMC's code path) vs DAQP vs quadprog ...")
    f = out / "qp.json"
    f.unlink(missing_ok=True)
    rc, text = run([sys.executable, str(ROOT / "scripts" / "bench_qp.py"), str(f)],
                   out / "qp.log", env)
    res = json.loads(f.read_text()) if rc == 0 and f.exists() else {}
    if rc != 0 or not res:
        last = (text.strip().splitlines() or ["no output"])[-1]
        res = {"error": f"bench_qp.py exited {rc}: {last} (log {out / 'qp.log'})"}
        say(f"  FAILED: {res['error']}")
    res["load"] = round(os.getloadavg()[0], 2)
    return res


def inprocess(out: Path, env: dict[str, str]) -> list[dict[str, Any]]:
    """scripts/bench_inprocess.py, trot 1 m/s and flying trot 3.2 m/s, 10 s each."""
    rows = []
    for gait, vx in (("trot", 1.0), ("flying_trot", 3.2)):
        say(f"in-process harness, {gait} {vx} m/s ...")
        rc, text = run([sys.executable, str(ROOT / "scripts" / "bench_inprocess.py"), gait,
                        str(vx), "10"], out / f"inprocess_{gait}.log", env)
        m = re.search(r"real-time factor ([0-9.]+)", text)
        v = re.search(r"mean vx last 5 s ([-0-9.]+)", text)
        rows.append({"gait": gait, "vx_cmd": vx, "status": rc,
                     "rtf": float(m.group(1)) if m else None,
                     "mean_vx": float(v.group(1)) if v else None,
                     "load": round(os.getloadavg()[0], 2)})
    return rows


# ------------------------------------------------------------------------------ profile
CATEGORIES = (
    ("rclpy publish (C: convert + serialize + DDS write)", lambda f, fn: "publish" in fn
     and "_rclpy_pybind11" in fn),
    ("rclpy executor (C: take, deserialize, dispatch)", lambda f, fn: "spin_until" in fn),
    ("ROS message objects (Python __init__/setters)", lambda f, fn: "/msg/_" in f),
    ("rclpy Python layer", lambda f, fn: "/rclpy/" in f),
    ("MuJoCo", lambda f, fn: "mujoco" in fn or "mujoco" in f),
    ("ProxSuite", lambda f, fn: "proxsuite" in fn or "proxsuite" in f),
    ("numpy", lambda f, fn: "numpy" in f or "numpy" in fn),
    ("our code (scalf_*)", lambda f, fn: "scalf_" in f or "bench_inprocess" in f),
)


def profile_summary(prof: Path, top: int = 6) -> dict[str, Any]:
    """Where one node's CPU time goes: categories (of tottime) and the top functions."""
    st = pstats.Stats(str(prof))
    total = st.total_tt  # type: ignore[attr-defined]
    cats: dict[str, float] = {}
    funcs = []
    for (f, line, fn), (_cc, _nc, tt, _ct, _callers) in st.stats.items():  # type: ignore
        cat = next((c for c, pred in CATEGORIES if pred(f, fn)), "other (Python builtins)")
        cats[cat] = cats.get(cat, 0.0) + tt
        short = re.sub(r"^.*/(site-packages|build)/", "", f)
        funcs.append((tt, f"{short}:{line}({fn})" if line else fn))
    funcs.sort(reverse=True)
    return {"cpu_s": round(total, 2),
            "categories": {k: round(100.0 * v / total, 1) for k, v in
                           sorted(cats.items(), key=lambda kv: -kv[1])} if total else {},
            "top": [{"function": fn, "percent": round(100.0 * tt / total, 1)}
                    for tt, fn in funcs[:top]] if total else []}


def profile(out: Path, seconds: float, env: dict[str, str]) -> dict[str, Any]:
    """The 500 Hz trot with SCALF_PROFILE set; a summary per node."""
    pdir = out / "profile"
    penv = dict(env, SCALF_PROFILE=str(pdir))
    rows = lockstep(out, [500], seconds, penv, tag="_profiled", gaits=("trot",))
    res: dict[str, Any] = {"run": rows[0] if rows else {}, "nodes": {}}
    for node in control_names():
        f = pdir / f"{node}.prof"
        if f.exists():
            res["nodes"][node] = profile_summary(f)
    say("profile of the in-process harness (trot 1 m/s, 10 s) ...")
    f = pdir / "inprocess.prof"
    run([sys.executable, "-m", "cProfile", "-o", str(f), str(ROOT / "scripts" /
         "bench_inprocess.py"), "trot", "1.0", "10"], out / "inprocess_profile.log", env)
    if f.exists():
        res["nodes"]["in-process harness"] = profile_summary(f, top=10)
    return res


# ------------------------------------------------------------------------------ report
def machine() -> dict[str, Any]:
    """What the numbers were measured on."""
    cpu = ""
    try:
        cpu = next(ln.split(":", 1)[1].strip() for ln in
                   Path("/proc/cpuinfo").read_text().splitlines() if ln.startswith("model name"))
    except (OSError, StopIteration):
        pass
    versions = {}
    for mod in ("rclpy", "mujoco", "proxsuite", "numpy"):
        try:
            from importlib.metadata import version
            versions[mod] = version({"rclpy": "ros-jazzy-rclpy"}.get(mod, mod))
        except Exception:  # noqa: BLE001 - not installed that way
            versions[mod] = "?"
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
                            capture_output=True, text=True, check=False).stdout.strip()
    return {"date": datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
            "cpu": cpu, "cores": os.cpu_count(), "python": platform.python_version(),
            "os": platform.platform(), "versions": versions, "commit": commit,
            "rmw": os.environ.get("RMW_IMPLEMENTATION", "")}


def _f(v: Any, fmt: str = ".2f") -> str:
    return format(v, fmt) if isinstance(v, (int, float)) else "n/a"


def _ms(d: Any, key: str) -> str:
    return _f(d.get(key) if isinstance(d, dict) else None)


def _qrow(name: str, v: Any) -> str:
    if isinstance(v, dict):
        return f"| {name} | {v['median_us']:.1f} | {v['p99_us']:.1f} |"
    return f"| {name} | {v} | |"


def markdown(res: dict[str, Any], cmd: str) -> str:
    """docs/benchmarks.md."""
    from scalf_tools.evaluation.criteria import FALL_HEIGHT

    m = res["machine"]
    gen = res.get("generated_by") or f"`{cmd}` ({res['wall_min']:.1f} min)"
    out = ["# Benchmarks (issue 12)", "",
           f"Generated by {gen}. Every number below was measured in the run(s) named here; "
           "nothing is copied from elsewhere."
           + (f" The sections it skipped come from the previous run, at commit "
              f"{res['merged_from']}, on the same machine."
              if "merged_from" in res and "generated_by" not in res else ""),
           "",
           f"- Machine: {m['cpu']}, {m['cores']} cores, {m['os']}, Python {m['python']}, "
           f"no GPU; load average (1 min) {res['load_start']:.2f} at the start"
           + (f", {res['load_end']:.2f} at the end." if res.get("load_end") is not None
              else "."),
           f"- Software: commit {m['commit']}, rclpy {m['versions']['rclpy']} "
           f"({m['rmw']}, EventsExecutor), MuJoCo {m['versions']['mujoco']}, ProxSuite "
           f"{m['versions']['proxsuite']}, numpy {m['versions']['numpy']}; {m['date']}.", ""]
    out += ["## Targets", "", "| target | measured | met |", "|---|---|---|"]
    for line in res.get("targets", []):
        out.append(f"| {line[0]} | {line[1]} | {'yes' if line[2] else '**no**'} |")
    ls = res.get("lockstep", [])
    if ls:
        out += ["", "## Lockstep: the full graph over DDS", "",
                "Every node its own process (sim, estimator, VMC, gait FSM, planner), plus "
                "the recorder and the scenario runner, as `scripts/run_scenario.sh` runs "
                "them. Real-time factor = sim time / wall time of the whole run. Latency = "
                "/joint_states -> /joint_commands of one tick (wall, from the bag's DDS "
                "timestamps).", "",
                "| gait | control [Hz] | sim [s] | wall [s] | real-time factor | "
                "tick period median / p99 [ms] | sensor -> command median / p99 [ms] | "
                "checks | load |",
                "|---|---|---|---|---|---|---|---|---|"]
        for r in ls:
            tp, lat = r.get("tick_wall_period_ms", {}), r.get(
                "joint_states_to_joint_commands_ms", {})
            out.append(f"| {r['gait']} | {r['rate_hz']} | {_f(r.get('sim_s'), '.1f')} | "
                       f"{_f(r.get('wall_s'), '.1f')} | **{_f(r.get('rtf'), '.3f')}** | "
                       f"{_ms(tp, 'median')} / {_ms(tp, 'p99')} | {_ms(lat, 'median')} / "
                       f"{_ms(lat, 'p99')} | "
                       f"{'pass' if r.get('passed') else 'FAIL'} | {r['load_start']:.2f} |")
        out += ["", "Per-node CPU during each run (% of one core; 200 % = both cores):", "",
                "| gait | Hz | " + " | ".join(NODES) + " | sum |",
                "|---|---|" + "---|" * (len(NODES) + 1)]
        for r in ls:
            c = r.get("cpu_percent", {})
            out.append(f"| {r['gait']} | {r['rate_hz']} | "
                       + " | ".join(_f(c.get(n), ".0f") for n in NODES)
                       + f" | {_f(sum(c.values()), '.0f') if c else 'n/a'} |")
    rt = res.get("realtime", [])
    if rt:
        out += ["", "## Realtime mode", "",
                "`scripts/bench_realtime.sh`: `scripts/bringup.sh` (realtime, the gait FSM, "
                "planner and recorder at nice 10), 30 s of trot at 0.5 m/s. A period is "
                "missed unless the sim stepped in it with the command answering the tick it "
                "published one period before. Round trip = sensor publication -> command "
                "arrival at the sim (wall).", "",
                "| control [Hz] | missed | periods | one tick late | not stepped | "
                "round trip median [ms] | round trip p99 (worst 1 s) [ms] | robot "
                "(lowest torso) | load |", "|---|---|---|---|---|---|---|---|---|"]
        for r in rt:
            fell = r.get("min_height_m")
            out.append(f"| {r['rate_hz']} | **{_f(r.get('missed_percent'))} %** | "
                       f"{r.get('periods', 'n/a')} | {r.get('one_tick_late', 'n/a')} | "
                       f"{r.get('not_stepped', 'n/a')} | {_f(r.get('latency_ms_p50_median'))} "
                       f"| {_f(r.get('latency_ms_p99_worst_second'))} | "
                       f"{'FELL' if isinstance(fell, float) and fell < FALL_HEIGHT else 'up'} "
                       f"({_f(fell)} m) | {r.get('loadavg_1min_start_end', ['n/a'])[0]} |")
    q = res.get("qp")
    if q and "error" in q:
        out += ["", "## QP solve time", "", f"**Not measured**: {q['error']}."]
    elif q:
        out += ["", "## QP solve time", "",
                f"`scripts/bench_qp.py`: {q.get('problems', 'n/a')} force-distribution "
                "problems recorded from the in-process harness (trot 1 m/s, flying trot "
                "3 m/s) as the VMC posed them, solved in one process by a fresh "
                "`ForceDistributionQP` (the VMC's code path: warm starts) and by DAQP and "
                "quadprog on the same data (their matrices built beforehand). "
                f"Load {q.get('load')}.", "",
                "| solver | median [us] | p99 [us] |", "|---|---|---|",
                _qrow("ProxSuite, solve (the VMC's solve call)", q.get("proxsuite_solve")),
                _qrow("ProxSuite, whole VMC call (matrices + solve)",
                      q.get("proxsuite_vmc_call")),
                _qrow("DAQP", q.get("daqp_solve")), _qrow("quadprog", q.get("quadprog_solve"))]
        for k in ("daqp_max_force_difference_N", "quadprog_max_force_difference_N"):
            if k in q:
                out.append(f"\n{k.replace('_', ' ')}: {_f(q[k], '.3g')}")
    ip = res.get("inprocess", [])
    if ip:
        out += ["", "## In-process harness", "",
                "`scripts/bench_inprocess.py`: the same cores (sim, estimator, FSM, planner, "
                "VMC) called in one Python process, no ROS, 500 Hz control, 1 kHz physics.",
                "", "| gait | command [m/s] | mean vx last 5 s [m/s] | real-time factor |",
                "|---|---|---|---|"]
        for r in ip:
            out.append(f"| {r['gait']} | {r['vx_cmd']} | {_f(r.get('mean_vx'), '.3f')} | "
                       f"**{_f(r.get('rtf'))}** |")
    pr = res.get("profile", {})
    if pr.get("nodes"):
        run_ = pr.get("run", {})
        out += ["", "## Profile: where the time goes", "",
                "The 500 Hz trot again with `SCALF_PROFILE=DIR` (a CPU-time cProfile of each "
                "node's spin; it slows the run: real-time factor "
                f"{_f(run_.get('rtf'), '.3f')} profiled). Share of each node's CPU time by "
                "where it was spent (self time):", ""]
        for node, s in pr["nodes"].items():
            cats = ", ".join(f"{k} {v:.0f} %" for k, v in s["categories"].items() if v >= 1.0)
            tops = "; ".join(f"`{t['function']}` {t['percent']:.0f} %" for t in s["top"][:4])
            out += [f"- **{node}** ({s['cpu_s']:.1f} s CPU): {cats}.", f"  Top: {tops}."]
    out += ["", "## Reading", "", res.get("reading", "").strip(), ""]
    return "\n".join(out)


def targets(res: dict[str, Any]) -> list[tuple[str, str, bool]]:
    """(target, measured, met) for issue 12's and issue 10's targets."""
    t = []
    r500 = next((r for r in res.get("lockstep", [])
                 if r["gait"] == "trot" and r["rate_hz"] == 500), None)
    if r500 and isinstance(r500.get("rtf"), float):
        t.append(("lockstep full graph, trot 500 Hz: real-time factor >= 2.0",
                  f"{r500['rtf']:.3f}", r500["rtf"] >= TARGETS["lockstep_rtf_500"]))
    q = res.get("qp", {})
    ps, da, qg = q.get("proxsuite_solve"), q.get("daqp_solve"), q.get("quadprog_solve")
    if isinstance(ps, dict):
        t.append(("QP median <= 15 us", f"{ps['median_us']:.1f} us",
                  ps["median_us"] <= TARGETS["qp_median_us"]))
        t.append(("QP p99 <= 50 us", f"{ps['p99_us']:.1f} us",
                  ps["p99_us"] <= TARGETS["qp_p99_us"]))
        if isinstance(da, dict) and isinstance(qg, dict):
            faster = all(ps[k] < o[k] for o in (da, qg) for k in ("median_us", "p99_us"))
            t.append(("QP faster than DAQP and quadprog (median and p99)",
                      f"ProxSuite {ps['median_us']:.1f}/{ps['p99_us']:.1f}, DAQP "
                      f"{da['median_us']:.1f}/{da['p99_us']:.1f}, quadprog "
                      f"{qg['median_us']:.1f}/{qg['p99_us']:.1f} us", faster))
    for r in res.get("inprocess", []):
        if isinstance(r.get("rtf"), float):
            t.append((f"in-process harness ({r['gait']}) >= 20x real time",
                      f"{r['rtf']:.2f}x", r["rtf"] >= TARGETS["inprocess_rtf"]))
    for r in res.get("realtime", []):
        if isinstance(r.get("missed_percent"), (int, float)):
            t.append((f"realtime {r['rate_hz']} Hz trot: < 1 % missed deadlines (issue 10)",
                      f"{r['missed_percent']:.2f} %",
                      r["missed_percent"] < TARGETS["realtime_missed_percent"]))
    return t


def main() -> int:
    """Run the selected benchmarks, print the targets table, write JSON and Markdown."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--out", default=str(ROOT / "out" / "bench"))
    ap.add_argument("--doc", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--quick", action="store_true", help="500 Hz only, 10 s runs")
    ap.add_argument("--no-profile", action="store_true")
    ap.add_argument("--skip", default="", help="comma list of sections to skip")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other sections of OUT/results.json (re-run only some)")
    ap.add_argument("--reading", default=str(ROOT / "docs" / "benchmarks_reading.md"),
                    help="hand-written interpretation appended to the doc (if it exists)")
    a = ap.parse_args()
    skip = set(filter(None, a.skip.split(",")))
    if a.no_profile:
        skip.add("profile")
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = dict(os.environ)
    rates, seconds = ([500], 10.0) if a.quick else ([250, 500, 1000], 20.0)
    t0 = time.monotonic()
    res: dict[str, Any] = {"machine": machine(), "load_start": os.getloadavg()[0]}
    if a.merge and (out / "results.json").exists():
        old = json.loads((out / "results.json").read_text())
        res.update({k: old[k] for k in ("lockstep", "realtime", "qp", "inprocess", "profile")
                    if k in old and k in skip})
        res["merged_from"] = old.get("merged_from", old.get("machine", {}).get("commit", "?"))
        if skip >= {"lockstep", "realtime", "qp", "inprocess", "profile"}:
            # nothing re-run: only the text is regenerated (e.g. a new reading)
            res.update({k: old[k] for k in ("machine", "load_start", "generated_by")
                        if k in old})
            res["text_only"] = old
    say(f"{res['machine']['cores']} cores, load {res['load_start']:.2f}; results in {out}")
    if "lockstep" not in skip:
        res["lockstep"] = lockstep(out, rates, seconds, env)
    if "realtime" not in skip:
        res["realtime"] = realtime(out, [500] if a.quick else [500, 250, 200, 100],
                                   10.0 if a.quick else 30.0, env)
    if "qp" not in skip:
        res["qp"] = qp(out, env)
    if "inprocess" not in skip:
        res["inprocess"] = inprocess(out, env)
    if "profile" not in skip:
        res["profile"] = profile(out, seconds, env)
    res["load_end"] = os.getloadavg()[0]
    res["wall_min"] = (time.monotonic() - t0) / 60.0
    if "text_only" in res:
        prev = res.pop("text_only")
        res["load_end"], res["wall_min"] = prev.get("load_end", 0.0), prev.get("wall_min", 0.0)
    res["targets"] = targets(res)
    reading = Path(a.reading)
    res["reading"] = reading.read_text() if reading.exists() else ""
    (out / "results.json").write_text(json.dumps(res, indent=1, default=str))
    cmd = "scripts/bench.sh" + (" " + " ".join(sys.argv[1:]) if sys.argv[1:] else "")
    Path(a.doc).write_text(markdown(res, cmd))
    print()
    for name, value, met in res["targets"]:
        print(f"  {'MET ' if met else 'MISS'}  {name}: {value}")
    say(f"wrote {a.doc} and {out / 'results.json'} ({res['wall_min']:.1f} min)")
    failed = [r for r in res.get("lockstep", []) if r.get("rtf") is None]
    if "error" in res.get("qp", {}):
        failed.append(res["qp"])
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
