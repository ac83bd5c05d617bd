# shellcheck shell=bash
# The one `ros2 run` line behind every per-node script (scripts/sim.sh, estimator.sh, vmc.sh,
# gait_fsm.sh, planner.sh): source me, define `scalf_node_option` for the node's own options
# (it appends to SCALF_ROS_ARGS and sets SCALF_SHIFT, or returns 1 for an unknown option),
# then call `scalf_node PKG EXE "$@"`.
#
# It runs `ros2 run PKG EXE --ros-args --params-file <prefix>/share/PKG/config/EXE.yaml ...`
# (the installed parameter file of the package, found with `ros2 pkg prefix PKG`), then the
# node's options, then the common ones, in this order, so later values win:
#   --params-file FILE   a further parameter file
#   -p NAME:=VALUE       one parameter (repeatable)
#   --log-level LEVEL    debug | info | warn | error | fatal
#   --dry-run            print the command instead of running it
#   -- ARGS...           appended after --ros-args as they are (remaps etc.)
# The node replaces the script (exec): signals reach it directly. Uses ROS_DOMAIN_ID.

SCALF_ROS_ARGS=()
SCALF_SHIFT=1

# Print the comment block at the top of the calling script (its usage).
scalf_usage() {
  sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"
  exit "${1:-0}"
}

# scalf_need_arg OPTION "$@": fail unless OPTION has a value.
scalf_need_arg() {
  if [ $# -lt 2 ] || [ -z "$2" ]; then
    echo "$(basename "$0"): $1 needs a value (see --help)" >&2
    exit 2
  fi
}

# scalf_float VALUE: VALUE as a ROS double literal (250 -> 250.0).
scalf_float() {
  case "$1" in
    *.* | *e* | *E*) echo "$1" ;;
    *) echo "$1.0" ;;
  esac
}

scalf_node() {
  local pkg="$1" exe="$2" dry=0
  shift 2
  local -a common=() extra=()
  while [ $# -gt 0 ]; do
    case "$1" in
      -h|--help) scalf_usage 0 ;;
      --params-file) scalf_need_arg "$@"; common+=(--params-file "$2"); shift 2 ;;
      -p|--param) scalf_need_arg "$@"; common+=(-p "$2"); shift 2 ;;
      --log-level) scalf_need_arg "$@"; common+=(--log-level "$2"); shift 2 ;;
      --dry-run) dry=1; shift ;;
      --) shift; extra=("$@"); break ;;
      *)
        SCALF_SHIFT=1
        if declare -F scalf_node_option >/dev/null && scalf_node_option "$@"; then
          shift "$SCALF_SHIFT"
        else
          echo "$(basename "$0"): unknown option '$1' (see --help)" >&2
          exit 2
        fi
        ;;
    esac
  done
  if [ -z "${SCALF_ROOT:-}" ] || ! command -v ros2 >/dev/null 2>&1; then
    # shellcheck disable=SC1091
    source "$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)/env.sh"
  fi
  local prefix
  if ! prefix="$(ros2 pkg prefix "$pkg" 2>/dev/null)"; then
    echo "$(basename "$0"): package $pkg is not built; run scripts/setup.sh first" >&2
    exit 2
  fi
  local cmd=(ros2 run "$pkg" "$exe" --ros-args
             --params-file "$prefix/share/$pkg/config/$exe.yaml"
             "${SCALF_ROS_ARGS[@]}" "${common[@]}" "${extra[@]}")
  if [ "$dry" = 1 ]; then
    echo "${cmd[*]}"
    exit 0
  fi
  exec "${cmd[@]}"
}
