# shellcheck shell=bash
# Child processes of the bring-up scripts (bringup.sh, demo.sh, bench_realtime.sh): source me.
#
# Every child is started with job control on, so it runs in its own process group with the
# default SIGINT disposition (a non-interactive bash would otherwise start it with SIGINT
# ignored). A terminal's Ctrl-C then reaches only the script, which stops each child exactly
# once: SIGINT to the child's process group, then SIGTERM, then SIGKILL for what is left.
#
#   scalf_spawn NAME LOG CMD [ARG...]   start CMD (stdin /dev/null, stdout+stderr to LOG,
#                                       LOG "-" = inherit); its pid is SCALF_LAST_PID
#   scalf_dead_children                 print the names of children that have exited
#   scalf_stop_all [GRACE]              stop every child (GRACE s after SIGINT, default 4;
#                                       then 1 s after SIGTERM); status 1 if one needed more
#                                       than SIGINT. Idempotent.
# Messages go to stderr, prefixed with SCALF_TAG (default [scalf]).

SCALF_CHILD_PIDS=()
SCALF_CHILD_NAMES=()
SCALF_LAST_PID=""
SCALF_TAG="${SCALF_TAG:-[scalf]}"

scalf_spawn() {
  local name="$1" log="$2"
  shift 2
  local had_m=0
  case $- in *m*) had_m=1 ;; esac
  set -m
  if [ "$log" = - ]; then
    "$@" </dev/null &
  else
    "$@" </dev/null >"$log" 2>&1 &
  fi
  SCALF_LAST_PID=$!
  [ "$had_m" = 1 ] || set +m
  SCALF_CHILD_PIDS+=("$SCALF_LAST_PID")
  SCALF_CHILD_NAMES+=("$name")
}

# True while any process of the child's process group is alive.
_scalf_group_alive() { kill -0 -- "-$1" 2>/dev/null; }

scalf_dead_children() {
  local i
  for i in "${!SCALF_CHILD_PIDS[@]}"; do
    kill -0 "${SCALF_CHILD_PIDS[$i]}" 2>/dev/null || echo "${SCALF_CHILD_NAMES[$i]}"
  done
}

_scalf_signal_alive() {
  local sig="$1" i pid sent=""
  for i in "${!SCALF_CHILD_PIDS[@]}"; do
    pid="${SCALF_CHILD_PIDS[$i]}"
    if _scalf_group_alive "$pid"; then
      kill "-$sig" -- "-$pid" 2>/dev/null || true
      sent="$sent ${SCALF_CHILD_NAMES[$i]}"
    fi
  done
  echo "$sent"
}

# Wait up to $1 seconds for every child's process group to be gone.
_scalf_wait_groups() {
  local steps i pid alive
  steps=$(awk -v s="$1" 'BEGIN { printf "%d", s * 20 }')
  for ((i = 0; i <= steps; i++)); do
    alive=0
    for pid in "${SCALF_CHILD_PIDS[@]}"; do
      if _scalf_group_alive "$pid"; then alive=1; break; fi
    done
    [ "$alive" = 0 ] && return 0
    sleep 0.05 || true
  done
  return 1
}

scalf_stop_all() {
  local grace="${1:-4}" left rc=0 pid
  [ "${#SCALF_CHILD_PIDS[@]}" -gt 0 ] || return 0
  _scalf_signal_alive INT >/dev/null
  if ! _scalf_wait_groups "$grace"; then
    left="$(_scalf_signal_alive TERM)"
    echo "$SCALF_TAG still running ${grace} s after SIGINT, sent SIGTERM:$left" >&2
    rc=1
    if ! _scalf_wait_groups 1; then
      left="$(_scalf_signal_alive KILL)"
      echo "$SCALF_TAG still running after SIGTERM, sent SIGKILL:$left" >&2
      _scalf_wait_groups 1 || true
    fi
  fi
  # Reap (bash keeps the exit statuses); the processes are already gone.
  for pid in "${SCALF_CHILD_PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
  SCALF_CHILD_PIDS=()
  SCALF_CHILD_NAMES=()
  return "$rc"
}
