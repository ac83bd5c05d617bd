#!/usr/bin/env bash
# The state estimator: `ros2 run scalf_estimator estimator` with its installed
# config/estimator.yaml.
#   scripts/estimator.sh [--rate HZ] [--params-file FILE] [-p NAME:=VALUE]
#                        [--log-level LEVEL] [--dry-run] [-- ROS_ARGS...]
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
scalf_node scalf_estimator estimator "$@"
