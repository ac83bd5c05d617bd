#!/usr/bin/env bash
# README command 1: set up if needed, then the showcase. Until the scenario runner lands
# (issue 9) it starts the whole graph in lockstep with the per-node scripts (scripts/sim.sh,
# estimator.sh, vmc.sh, gait_fsm.sh, planner.sh: `ros2 run` with each package's config) and
# drives it through a trot programme: stand, trot in place, 1.0 and 2.0 m/s, a turn, stop,
# stand. It prints progress and a summary measured in ground truth. On exit (also Ctrl-C)
# every node is stopped as scripts/bringup.sh does it (scripts/lib/procs.sh).
# Logs of every node go to $OUT (default out/demo).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
OUT="${OUT:-$ROOT/out/demo}"
mkdir -p "$OUT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
SCALF_TAG="[demo]"
# shellcheck disable=SC1091
source "$ROOT/scripts/lib/procs.sh"   # the start/stop logic of scripts/bringup.sh
trap 'scalf_stop_all 5 || true' EXIT
echo "[demo] starting the graph (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $OUT)"
scalf_spawn sim "$OUT/sim.log" "$ROOT/scripts/sim.sh" --lockstep
for node in estimator vmc gait_fsm planner; do
  scalf_spawn "$node" "$OUT/$node.log" "$ROOT/scripts/$node.sh"
done
echo "[demo] trot programme: 24 s of sim time (lockstep; wall time depends on the machine)"
ros2 run scalf_tools demo_operator
