#!/usr/bin/env bash
# The MuJoCo sim bridge: `ros2 run scalf_sim sim` with its installed config/sim.yaml.
#   scripts/sim.sh [--realtime | --lockstep] [--world NAME] [--rate HZ] [--viewer]
#                  [--params-file FILE] [-p NAME:=VALUE] [--log-level LEVEL] [--dry-run]
#                  [-- ROS_ARGS...]
#   --realtime     step on a wall-clock timer with the newest command (mode:=realtime)
#   --lockstep     wait for the command of every tick (the default of sim.yaml)
#   --world NAME   flat | slope | rough | pendulum | block (default flat)
#   --rate HZ      control rate; give the same --rate to estimator.sh, vmc.sh, gait_fsm.sh
#   --viewer       MuJoCo passive viewer window (needs a display; headless by default)
# The other options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node_option() {
  case "$1" in
    --realtime) SCALF_ROS_ARGS+=(-p mode:=realtime) ;;
    --lockstep) SCALF_ROS_ARGS+=(-p mode:=lockstep) ;;
    --world) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "world:=$2"); SCALF_SHIFT=2 ;;
    --rate) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "control_rate:=$(scalf_float "$2")"); SCALF_SHIFT=2 ;;
    --viewer) SCALF_ROS_ARGS+=(-p viewer:=true) ;;
    *) return 1 ;;
  esac
}
scalf_node scalf_sim sim "$@"
