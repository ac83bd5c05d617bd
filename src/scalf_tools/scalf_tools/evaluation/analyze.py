"""Bag analysis: metrics as JSON and PNG plots of one run (no rclpy; built on rosbags).

`scripts/analyze.sh BAG [--out DIR]` = `python -m scalf_tools.evaluation.analyze BAG [--out
DIR]`. Writes DIR/metrics.json (default DIR: `<bag>_analysis`) and DIR/*.png.

What is measured (docs/recording.md has the long form):

- Poses: /ground_truth/odom (the truth, preferred) else /odom. Time is the header stamp
  (sim time); repeated stamps (the sim re-sends tick 0 while it waits) count once.
- distance: horizontal path length and net displacement of the torso.
- segments: the run is cut where the command (/cmd_vel, else /gait_state.cmd_vel) or the
  gait (/gait_state) changes, else into `--segment` s windows; per segment the mean speed and
  mean vx, vy (yaw-aligned frame) and yaw rate.
- velocity_tracking: actual vx, vy (yaw-aligned body frame) and yaw rate against each
  reference present: /cmd_vel (held until the next message, zero before the first),
  /gait_state.cmd_vel (the FSM's clamped command), /leg_targets vx, vy, yaw_rate (planned).
- attitude: roll, pitch [deg] and torso height z [m] statistics.
- falls: intervals in which the torso has fallen (`scalf_tools.evaluation.criteria`: z below
  FALL_HEIGHT or |roll| or |pitch| beyond FALL_ANGLE_DEG).
- flight_phases: flight phases (`criteria`: all four /foot_contacts normal forces below
  `--flight-threshold` N); count and durations (a phase of n ticks lasts n * dt).
- estimator_error: /odom minus /ground_truth/odom at equal stamps: position, body-frame
  velocity (both twists are in base_link) and roll/pitch/yaw.
- qp_solve_time: /force_distribution.solve_time of the ticks that ran the QP, status counts.
- control_loop_latency: wall-clock time between the publications of one tick's messages,
  from the DDS source timestamps the recorder stores as MCAP publish_time (one host clock):
  /joint_states -> /odom (estimator), /odom -> /joint_commands (controller), /joint_states ->
  /joint_commands (sensor to command), /joint_commands -> next /joint_states (sim step), and
  the wall period of a tick with the real-time factor. In lockstep the sim-time latency is
  zero by construction (the command of tick k carries t_k and is applied at tick k).

A metric whose inputs are missing is null, and `null_reasons` says why; the analysis never
fails because a topic is absent. A truncated or corrupt bag is read as far as it is intact
and `bag.problems` says what was lost.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import numpy as np

from scalf_tools.bag import BagError, open_bag
from scalf_tools.evaluation.criteria import FLIGHT_THRESHOLD
from scalf_tools.evaluation.metrics import compute_metrics
from scalf_tools.evaluation.plots import make_plots
from scalf_tools.evaluation.run_data import load_run


def analyze(bag_path: str | Path, out_dir: str | Path | None = None, plots: bool = True,
            flight_threshold: float = FLIGHT_THRESHOLD, segment_window: float = 5.0,
            quiet: bool = False) -> dict[str, Any]:
    """Analyse one bag; write metrics.json (and the plots) to `out_dir`; return the report."""
    bag_path = Path(bag_path)
    out = Path(out_dir) if out_dir else bag_path.with_name(bag_path.name + "_analysis")
    out.mkdir(parents=True, exist_ok=True)
    with open_bag(bag_path, quiet=quiet) as bag:
        run = load_run(bag)
        report: dict[str, Any] = {
            "bag": {"path": str(bag_path), "salvaged": bag.salvaged, "problems": bag.problems,
                    "start_s": bag.start_time * 1e-9, "end_s": bag.end_time * 1e-9,
                    "topics": run.topics}}
        report.update(compute_metrics(run, flight_threshold, segment_window))
        if plots:
            report["plots"], report["plot_null_reasons"] = make_plots(run, out,
                                                                      flight_threshold)
    (out / "metrics.json").write_text(json.dumps(report, indent=2, default=json_default),
                                      encoding="utf-8")
    report["out_dir"] = str(out)
    return report


def json_default(o: Any) -> Any:
    """json.dumps `default` for numpy scalars and arrays and paths."""
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON serializable: {type(o).__name__}")


def summary(report: dict[str, Any]) -> str:
    """A few lines for the terminal."""
    m = report["metrics"]
    lines = [f"bag {report['bag']['path']}: {sum(report['bag']['topics'].values())} messages, "
             f"{report['bag']['end_s'] - report['bag']['start_s']:.2f} s"]
    if report["bag"]["problems"]:
        lines.append("  problems: " + "; ".join(report["bag"]["problems"]))
    if m["distance"]:
        lines.append(f"  distance {m['distance']['path_length_m']:.3f} m")
    if m["falls"]:
        lines.append(f"  falls {m['falls']['count']}")
    if m["flight_phases"]:
        lines.append(f"  flight phases {m['flight_phases']['count']}")
    if m["estimator_error"]:
        lines.append("  estimator horizontal error at the end "
                     f"{m['estimator_error']['horizontal_error_final_m']:.4f} m")
    if m["qp_solve_time"] and m["qp_solve_time"]["solve_time_us"]:
        lines.append(f"  QP solve median {m['qp_solve_time']['solve_time_us']['median']:.1f} us")
    lat = m["control_loop_latency"]
    if lat and lat.get("joint_states_to_joint_commands_ms"):
        lines.append("  sensor->command median "
                     f"{lat['joint_states_to_joint_commands_ms']['median']:.3f} ms, "
                     f"real-time factor {lat.get('real_time_factor', float('nan')):.2f}")
    for name, why in report["null_reasons"].items():
        lines.append(f"  {name}: null ({why})")
    lines.append(f"  written to {report['out_dir']}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> None:
    """CLI: `python -m scalf_tools.evaluation.analyze BAG [--out DIR]`."""
    ap = argparse.ArgumentParser(prog="analyze", description=__doc__.split("\n")[0])
    ap.add_argument("bag", help="bag directory (or .mcap file)")
    ap.add_argument("--out", help="output directory (default: <bag>_analysis)")
    ap.add_argument("--no-plots", action="store_true", help="metrics only")
    ap.add_argument("--flight-threshold", type=float, default=FLIGHT_THRESHOLD,
                    help=f"normal force below which a foot is unloaded [N] "
                         f"(default {FLIGHT_THRESHOLD:g})")
    ap.add_argument("--segment", type=float, default=5.0,
                    help="window length when the bag has no command [s] (default 5)")
    args = ap.parse_args(argv)
    try:
        report = analyze(args.bag, args.out, not args.no_plots, args.flight_threshold,
                         args.segment)
    except (BagError, OSError) as exc:
        print(f"analyze: {exc}", file=sys.stderr)
        sys.exit(2)
    print(summary(report))


if __name__ == "__main__":
    main()
