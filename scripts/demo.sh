#!/usr/bin/env bash
# README command 1: set up if needed, then run the showcase. Until the scenario runner lands it
# runs the best end-to-end thing that exists and says what it ran.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
cd "$ROOT"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
echo "[demo] interface self-test: one sample of every scalf_msgs type across two ros2 run processes"
ros2 run scalf_tools msg_selftest --ros-args -p mode:=pub &
pub=$!
trap 'kill -INT $pub 2>/dev/null || true; wait $pub 2>/dev/null || true' EXIT
timeout 30 ros2 run scalf_tools msg_selftest --ros-args -p mode:=echo | cut -c1-120
echo "[demo] done: every scalf_msgs type was published and received"
