#!/usr/bin/env bash
# The torso and foot trajectory planner: `ros2 run scalf_planner planner` with its installed
# config/planner.yaml.
#   scripts/planner.sh [--params-file FILE] [-p NAME:=VALUE] [--log-level LEVEL]
#                      [--dry-run] [-- ROS_ARGS...]
# The options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node scalf_planner planner "$@"
