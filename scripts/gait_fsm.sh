#!/usr/bin/env bash
# The gait state machine: `ros2 run scalf_gait_fsm gait_fsm` with its installed
# config/gait_fsm.yaml. It takes /gait_request and /cmd_vel (e.g. from teleop_keyboard).
#   scripts/gait_fsm.sh [--rate HZ] [--params-file FILE] [-p NAME:=VALUE]
#                       [--log-level LEVEL] [--dry-run] [-- ROS_ARGS...]
#   --rate HZ      nominal control rate (the sim's; used for the first dt)
# The other options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node_option() {
  case "$1" in
    --rate) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "control_rate:=$(scalf_float "$2")"); SCALF_SHIFT=2 ;;
    *) return 1 ;;
  esac
}
scalf_node scalf_gait_fsm gait_fsm "$@"
