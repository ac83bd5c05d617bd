#!/usr/bin/env bash
# The virtual model controller: `ros2 run scalf_vmc vmc` with its installed config/vmc.yaml.
#   scripts/vmc.sh [--realtime] [--rate HZ] [--params-file FILE] [-p NAME:=VALUE]
#                  [--log-level LEVEL] [--dry-run] [-- ROS_ARGS...]
#   --realtime     do not wait for the previous tick's /gait_state and /leg_targets
#                  (lockstep_inputs:=false): with a realtime sim, waiting only adds latency
#   --rate HZ      control rate (the sim's): the tick period of the input check
# The other options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node_option() {
  case "$1" in
    --realtime) SCALF_ROS_ARGS+=(-p lockstep_inputs:=false) ;;
    --rate) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "control_rate:=$(scalf_float "$2")"); SCALF_SHIFT=2 ;;
    *) return 1 ;;
  esac
}
scalf_node scalf_vmc vmc "$@"
