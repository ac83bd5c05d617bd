#!/usr/bin/env bash
# The Foxglove bridge: `ros2 run scalf_tools foxglove_bridge` with its installed
# config/foxglove_bridge.yaml. Open ws://HOST:PORT in Foxglove with the layout
# share/scalf_tools/config/foxglove_layout.json (docs/foxglove.md).
#   scripts/foxglove_bridge.sh [--port N] [--host ADDR] [--params-file FILE]
#                              [-p NAME:=VALUE] [--log-level LEVEL] [--dry-run] [-- ROS_ARGS...]
#   --port N       WebSocket port (default 8765; 0 = any free one, logged)
#   --host ADDR    interface to listen on (default 127.0.0.1; 0.0.0.0 opens it to the network)
# The other options are those of every node script (scripts/lib/node.sh). Uses ROS_DOMAIN_ID.
set -euo pipefail
# shellcheck disable=SC1091
source "$(dirname "${BASH_SOURCE[0]}")/lib/node.sh"
scalf_node_option() {
  case "$1" in
    --port) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "port:=$2"); SCALF_SHIFT=2 ;;
    --host) scalf_need_arg "$@"; SCALF_ROS_ARGS+=(-p "host:=$2"); SCALF_SHIFT=2 ;;
    *) return 1 ;;
  esac
}
scalf_node scalf_tools foxglove_bridge "$@"
