#!/usr/bin/env bash
# Record the running graph to a rosbag2 MCAP bag (docs/recording.md).
#   scripts/record.sh OUT_DIR [TOPIC ...] [--regex RE] [--exclude RE] [--chunk-size BYTES]
#                     [--compression none|lz4] [--wall-time] [-- ROS_ARGS ...]
# No TOPIC and no --regex: every topic, including ones that appear later. Stop with Ctrl-C
# (SIGINT) or SIGTERM: the bag is finalized. OUT_DIR must not exist. Uses ROS_DOMAIN_ID.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
usage() { sed -n '2,6s/^# \{0,1\}//p' "$0" >&2; exit 2; }
[ $# -ge 1 ] || usage
case "$1" in -h|--help) usage ;; esac
out="$1"; shift
topics=(); params=(); extra=()
while [ $# -gt 0 ]; do
  case "$1" in
    --regex) params+=(-p "regex:=$2"); shift 2 ;;
    --exclude) params+=(-p "exclude:=$2"); shift 2 ;;
    --chunk-size) params+=(-p "chunk_size:=$2"); shift 2 ;;
    --compression) params+=(-p "compression:=$2"); shift 2 ;;
    --wall-time) params+=(-p "time_source:=wall"); shift ;;
    --) shift; extra=("$@"); break ;;
    -h|--help) usage ;;
    -*) echo "record.sh: unknown option $1" >&2; usage ;;
    *) topics+=("$1"); shift ;;
  esac
done
if [ ${#topics[@]} -gt 0 ]; then
  params+=(-p "topics:=[$(IFS=,; echo "${topics[*]}")]")
fi
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec ros2 run scalf_tools record --ros-args -p "output:=$out" "${params[@]}" "${extra[@]}"
