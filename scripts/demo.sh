#!/usr/bin/env bash
# README command 1: set up if needed, then the showcase. Until the scenario runner lands
# (issue 9) it starts the whole graph with `ros2 run` in lockstep (sim, estimator, vmc,
# gait_fsm, planner) and drives it through a trot programme: stand, trot in place, 1.0 and
# 2.0 m/s, a turn, stop, stand. It prints progress and a summary measured in ground truth.
# Logs of every node go to $OUT (default out/demo).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
OUT="${OUT:-$ROOT/out/demo}"
mkdir -p "$OUT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill -INT "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do
    for _ in $(seq 50); do kill -0 "$pid" 2>/dev/null || break; sleep 0.1; done
    kill -TERM "$pid" 2>/dev/null || true
  done
}
trap cleanup EXIT
echo "[demo] starting the graph (ROS_DOMAIN_ID=$ROS_DOMAIN_ID, logs in $OUT)"
for node in "scalf_sim sim" "scalf_estimator estimator" "scalf_vmc vmc" \
            "scalf_gait_fsm gait_fsm" "scalf_planner planner"; do
  set -- $node
  ros2 run "$1" "$2" > "$OUT/$2.log" 2>&1 &
  pids+=($!)
done
echo "[demo] trot programme: 24 s of sim time (lockstep; wall time depends on the machine)"
ros2 run scalf_tools demo_operator
