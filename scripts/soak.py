"""Soak benchmark (issue 20): a long lockstep run of the whole graph over ROS, recorded.

    scripts/soak.sh [--minutes 30] [--seed 0] [--period 30] [--out out/soak]

Writes a scenario (OUT/soak.yaml: trot at 1 m/s and flying trot at 2.5 m/s, switched every
`--period` s of sim time, and a seeded random lateral push of 200-800 N every 7-13 s), runs it
with the scenario runner (`scalf_tools.operator.scenario_run`, recorder on, OUT/run/) while it
samples every node's resident memory every 10 s (OUT/rss.csv), then reports (OUT/soak.json and
a Markdown table on stdout):
- falls: the ground-truth falls metric and the falls the gait FSM detected;
- RSS per node: at 1 min of wall time, at the end, and the growth between [%];
- messages in the bag per topic against the ticks of the run (fewer only by the start-up,
  START_SLACK), and the recorder's count of lost messages (DDS sequence gaps).
This is a benchmark, not a test: it takes about twice its sim time on 2 cores. Exit status 0
when there was no fall, no lost message and every node grew less than 10 %, else 1.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import random
import re
import subprocess
import sys
import time
from pathlib import Path

import yaml

from scalf_tools.graph import CONTROL_GRAPH, TOOL_NODES

ROOT = Path(__file__).resolve().parents[1]
NODES = {n.name: f"{n.package}/{n.name}" for n in CONTROL_GRAPH + TOOL_NODES}  # -> pkg/exe
# Topics the graph publishes once per control tick (the bag must hold one per tick).
PER_TICK = ("/clock", "/joint_states", "/imu", "/foot_contacts", "/ground_truth/odom",
            "/terrain_range", "/odom", "/torso_state", "/gait_state", "/leg_targets",
            "/joint_commands", "/force_distribution", "/torso_wrench")
RSS_PERIOD = 10.0     # [s wall] between memory samples
RSS_BASELINE = 60.0   # [s wall] the growth is measured from the first sample after this
RSS_GROWTH_MAX = 10.0  # [%] issue 20
# [ticks] a per-tick topic may hold fewer messages than ticks by the start-up (the ticks
# before the estimator's first estimate, about 33) and more by the sim's re-sent tick 0
START_SLACK = 100


def soak_scenario(minutes: float, seed: int, period: float) -> dict:
    """The soak scenario: gait switches every `period` s and seeded random pushes."""
    rng = random.Random(seed)
    duration = 60.0 * minutes
    events: list[dict] = [{"t": 0.5, "gait": "trot"}, {"t": 1.0, "cmd_vel": {"vx": 1.0}}]
    t, flying = period, False
    while t < duration - 5.0:
        if flying:   # down to the trot speed first, then trot
            events += [{"t": t, "cmd_vel": {"vx": 1.5}}, {"t": t + 1.0, "gait": "trot"},
                       {"t": t + 3.0, "cmd_vel": {"vx": 1.0}}]
        else:        # up to the flying-trot speed in trot, then flying trot
            events += [{"t": t, "cmd_vel": {"vx": 2.0}}, {"t": t + 1.0, "gait": "flying_trot"},
                       {"t": t + 4.0, "cmd_vel": {"vx": 2.5}}]
        flying = not flying
        t += period
    t = 5.0
    while t < duration - 2.0:
        force = rng.uniform(200.0, 800.0) * (1.0 if rng.random() < 0.5 else -1.0)
        events.append({"t": round(t, 3), "push": {"force": [0.0, round(force, 1), 0.0]}})
        t += rng.uniform(7.0, 13.0)
    events.sort(key=lambda e: e["t"])
    return {"name": "soak", "description": f"soak: {minutes:g} min, gait switch every "
            f"{period:g} s, random lateral pushes (seed {seed})", "world": "flat",
            "duration": duration, "events": events, "checks": {"no_fall": True}}


def node_pids() -> dict[str, int]:
    """PIDs of the running graph's nodes, by the executable in their command line: this
    checkout's installed ones only (a graph of another clone has the same node names)."""
    out: dict[str, int] = {}
    prefix = str(ROOT / "ros2_ws" / "install") + "/"
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().split(b"\0")
        except OSError:
            continue
        for name, exe in NODES.items():
            if any(a.startswith(prefix) and a.endswith(f"/lib/{exe}")
                   for a in (arg.decode(errors="replace") for arg in cmd[:3])):
                out[name] = int(pid)
    return out


def rss_mib(pid: int) -> float | None:
    """Resident memory of a process [MiB], None if it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        return None
    return None


def sample(proc: subprocess.Popen, path: Path) -> list[dict]:
    """Memory samples every RSS_PERIOD until the runner exits; also written to `path`."""
    rows: list[dict] = []
    t0 = time.monotonic()
    with path.open("w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["wall_s", "node", "pid", "rss_mib"])
        while proc.poll() is None:
            now = time.monotonic() - t0
            for name, pid in sorted(node_pids().items()):
                r = rss_mib(pid)
                if r is not None:
                    rows.append({"wall": now, "node": name, "pid": pid, "rss": r})
                    w.writerow([f"{now:.1f}", name, pid, f"{r:.1f}"])
            fh.flush()
            try:
                proc.wait(timeout=RSS_PERIOD)
            except subprocess.TimeoutExpired:
                pass
    return rows


def rss_growth(rows: list[dict]) -> dict[str, dict]:
    """Per node: RSS at the first sample after RSS_BASELINE, at the end, the growth [%]."""
    out: dict[str, dict] = {}
    for node in sorted({r["node"] for r in rows}):
        mine = [r for r in rows if r["node"] == node]
        base = next((r for r in mine if r["wall"] >= RSS_BASELINE), None)
        if base is None or len({r["pid"] for r in mine}) != 1:
            out[node] = {"note": "too short a run, or the node restarted", "samples": len(mine)}
            continue
        last = mine[-1]
        out[node] = {"rss_1min_mib": round(base["rss"], 1), "rss_end_mib": round(last["rss"], 1),
                     "rss_max_mib": round(max(r["rss"] for r in mine), 1),
                     "growth_pct": round(100.0 * (last["rss"] - base["rss"]) / base["rss"], 2),
                     "samples": len(mine)}
    return out


def bag_counts(bag_dir: Path, duration: float, rate: float = 500.0) -> dict:
    """Messages per per-tick topic against the run's ticks (from the bag's summary)."""
    from scalf_tools.bag import open_bag

    ticks = int(round(duration * rate))
    with open_bag(bag_dir, quiet=True) as bag:
        counts = {t: (bag.topics[t].count if t in bag.topics else 0) for t in PER_TICK}
    return {"ticks": ticks, "per_topic": counts,
            "short": {t: ticks - n for t, n in counts.items() if n < ticks - START_SLACK}}


def main(argv: list[str] | None = None) -> int:
    """Entry point."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--minutes", type=float, default=30.0, help="sim time [min]")
    ap.add_argument("--seed", type=int, default=0, help="push sequence seed")
    ap.add_argument("--period", type=float, default=30.0, help="gait switch period [s]")
    ap.add_argument("--out", type=Path, default=ROOT / "out" / "soak")
    a = ap.parse_args(argv)
    if a.minutes <= 0.0 or a.period < 10.0:
        print("soak: --minutes must be > 0 and --period >= 10 s", file=sys.stderr)
        return 2
    a.out.mkdir(parents=True, exist_ok=True)
    sc = soak_scenario(a.minutes, a.seed, a.period)
    (a.out / "soak.yaml").write_text(yaml.safe_dump(sc, sort_keys=False))
    run = a.out / "run"
    cmd = [sys.executable, "-m", "scalf_tools.operator.scenario_run", str(a.out / "soak.yaml"),
           "--out", str(run), "--no-plots", "--progress", "60",
           "--timeout", str(max(600.0, 6.0 * sc["duration"]))]
    print(f"soak: {a.minutes:g} min of sim time, {len(sc['events'])} events; {' '.join(cmd)}",
          flush=True)
    wall0 = time.monotonic()
    proc = subprocess.Popen(cmd, cwd=ROOT)
    rows = sample(proc, a.out / "rss.csv")
    wall = time.monotonic() - wall0
    report = json.loads((run / "report.json").read_text()) if (run / "report.json").exists() \
        else {}
    metrics = report.get("metrics") or {}
    rec_log = (run / "logs" / "record.log").read_text(errors="replace") \
        if (run / "logs" / "record.log").exists() else ""
    lost = re.search(r"lost \(sequence gaps\): (\d+)", rec_log)
    result = {
        "minutes": a.minutes, "seed": a.seed, "wall_s": round(wall, 1),
        "runner_exit": proc.returncode,
        "falls": (metrics.get("falls") or {}).get("count"),
        "falls_detected": (metrics.get("falls_detected") or {}).get("count"),
        "lost_messages": int(lost.group(1)) if lost else None,
        "rss": rss_growth(rows),
        "bag": bag_counts(run / "bag", sc["duration"]) if (run / "bag").exists() else None,
    }
    (a.out / "soak.json").write_text(json.dumps(result, indent=2))
    print(f"\n| soak {a.minutes:g} min (seed {a.seed}) | value |\n|---|---|")
    for k in ("wall_s", "runner_exit", "falls", "falls_detected", "lost_messages"):
        print(f"| {k} | {result[k]} |")
    print("\n| node | RSS at 1 min [MiB] | at the end | max | growth [%] |\n|---|---|---|---|---|")
    for node, g in result["rss"].items():
        print(f"| {node} | {g.get('rss_1min_mib', '-')} | {g.get('rss_end_mib', '-')} | "
              f"{g.get('rss_max_mib', '-')} | {g.get('growth_pct', g.get('note'))} |")
    if result["bag"]:
        print(f"\nbag: {result['bag']['ticks']} ticks; per topic: {result['bag']['per_topic']}")
    ok = (proc.returncode == 0 and result["falls"] == 0 and result["lost_messages"] == 0
          and all(g.get("growth_pct", 100.0) < RSS_GROWTH_MAX for g in result["rss"].values())
          and result["bag"] is not None and not result["bag"]["short"])
    print(f"soak: {'OK' if ok else 'NOT OK'} (OUT: {a.out})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
