#!/usr/bin/env bash
# Replay a bag with its recorded timing (docs/recording.md).
#   scripts/replay.sh BAG [--rate R] [--topics /a,/b] [--regex RE] [--exclude RE]
#                     [--start SECONDS] [--duration SECONDS] [--loop]
#                     [--clock recorded|generated|off] [--remap /from:=/to ...]
#                     [--wait-for /a,/b|'*'] [--sync TOPIC] [-- ROS_ARGS ...]
# --rate 0 plays as fast as possible; --wait-for holds playback until those topics have a
# subscriber; --sync TOPIC waits after each bag instant for TOPIC stamped at least that time
# (lockstep replay into a node under test). Exits 0 at the end of the bag (unless --loop).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,9s/^# \{0,1\}//p' "$0" >&2; exit 2; }
[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage ;; esac
bag="$1"; shift
float() { case "$1" in *.*|*e*|*E*) echo "$1" ;; *) echo "$1.0" ;; esac; }  # ROS: 2 is an int
params=(); remaps=(); extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --rate) params+=(-p "rate:=$(float "$2")"); shift 2 ;;
    --topics) params+=(-p "topics:=[$2]"); shift 2 ;;
    --regex) params+=(-p "regex:=$2"); shift 2 ;;
    --exclude) params+=(-p "exclude:=$2"); shift 2 ;;
    --start) params+=(-p "start_offset:=$(float "$2")"); shift 2 ;;
    --duration) params+=(-p "duration:=$(float "$2")"); shift 2 ;;
    --loop) params+=(-p "loop:=true"); shift ;;
    --clock) params+=(-p "clock:=$2"); shift 2 ;;
    --remap) remaps+=(-r "$2"); shift 2 ;;
    --wait-for) params+=(-p "wait_topics:=[$2]"); shift 2 ;;
    --sync) params+=(-p "sync_topic:=$2"); shift 2 ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) usage ;;
    *) echo "replay.sh: unknown option $1" >&2; usage ;;
  esac
done
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec ros2 run scalf_tools replay --ros-args -p "bag:=$bag" "${params[@]}" "${remaps[@]}" \
  "${extra[@]}"
