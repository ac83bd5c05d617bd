#!/usr/bin/env bash
# The robot state publisher (/robot_description, /tf_static, /tf from /joint_states and /odom):
# `ros2 run scalf_description state_publisher` with its installed config/state_publisher.yaml.
#   scripts/state_publisher.sh [--params-file FILE] [-p NAME:=VALUE] [--log-level LEVEL]
#                              [--dry-run] [-- ROS_ARGS...]
# The options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node scalf_description state_publisher "$@"
