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
#   scalf_stop_all [GRACE]              stop every child (GRACE s, e.g. 3.5, after SIGINT:
#                                       SIGTERM, default 4; 1 s later SIGKILL); status 1 if one needed more
#                                       than SIGINT. Idempotent. SCALF_STOP_TIMES then holds
#                                       name=seconds after the SIGINT at which each was gone.
# Messages go to stderr, prefixed with SCALF_TAG (default [scalf]).

SCALF_CHILD_PIDS=()
SCALF_CHILD_NAMES=()
SCALF_LAST_PID=""
SCALF_STOP_TIMES=()
_SCALF_GONE=()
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

# True while any process of the child's process group is alive. A leader that has exited but
# is not reaped yet (a zombie: kill -0 still succeeds on it) is reaped here with `wait`, so an
# exited child never counts as running and never outlives the stop as a zombie.
_scalf_group_alive() {
  local pid="$1" stat=""
  kill -0 -- "-$pid" 2>/dev/null || return 1
  { read -r stat </proc/"$pid"/stat; } 2>/dev/null || true
  stat="${stat##*) }"
  if [ "${stat%% *}" = Z ]; then
    wait "$pid" 2>/dev/null || true
    kill -0 -- "-$pid" 2>/dev/null || return 1
  fi
  return 0
}

scalf_dead_children() {
  local i pid stat
  for i in "${!SCALF_CHILD_PIDS[@]}"; do
    pid="${SCALF_CHILD_PIDS[$i]}" stat=""
    { read -r stat </proc/"$pid"/stat; } 2>/dev/null || true
    stat="${stat##*) }"
    if ! kill -0 "$pid" 2>/dev/null || [ "${stat%% *}" = Z ]; then
      echo "${SCALF_CHILD_NAMES[$i]}"
    fi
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

# Wait until $1 tenths of a second after EPOCHREALTIME $2 for every child's process group to
# be gone; note when each one went in SCALF_STOP_TIMES (name=seconds after $2).
_scalf_wait_groups() {
  local limit="$1" start="$2" i now alive
  while :; do
    now=$EPOCHREALTIME
    alive=0
    for i in "${!SCALF_CHILD_PIDS[@]}"; do
      [ -z "${_SCALF_GONE[$i]:-}" ] || continue
      if _scalf_group_alive "${SCALF_CHILD_PIDS[$i]}"; then
        alive=1
      else
        _SCALF_GONE[$i]=1
        SCALF_STOP_TIMES+=("${SCALF_CHILD_NAMES[$i]}=$(_scalf_since "$start" "$now")")
      fi
    done
    [ "$alive" = 0 ] && return 0
    [ "$(_scalf_since "$start" "$now" | tr -d .)" -lt "$limit" ] || return 1
    sleep 0.05 || true
  done
}

# "S" or "S.T" seconds -> tenths (3.5 -> 35).
_scalf_tenths() {
  local s="$1"
  case "$s" in
    *.*) echo $(( ${s%%.*} * 10 + ${s#*.} )) ;;
    *) echo $(( s * 10 )) ;;
  esac
}

# Seconds from EPOCHREALTIME $1 to $2, one decimal ("1.3").
_scalf_since() {
  local a="${1/[.,]/}" b="${2/[.,]/}" d
  d=$(( (b - a) / 100000 ))
  printf '%d.%d' $((d / 10)) $((d % 10))
}

scalf_stop_all() {
  local grace left rc=0 pid start
  grace=$(_scalf_tenths "${1:-4}")
  SCALF_STOP_TIMES=()
  _SCALF_GONE=()
  [ "${#SCALF_CHILD_PIDS[@]}" -gt 0 ] || return 0
  start=$EPOCHREALTIME
  _scalf_signal_alive INT >/dev/null
  if ! _scalf_wait_groups "$grace" "$start"; then
    left="$(_scalf_signal_alive TERM)"
    echo "$SCALF_TAG still running ${1:-4} s after SIGINT, sent SIGTERM:$left" >&2
    rc=1
    if ! _scalf_wait_groups "$((grace + 10))" "$start"; then
      left="$(_scalf_signal_alive KILL)"
      echo "$SCALF_TAG still running 1 s after SIGTERM, sent SIGKILL:$left" >&2
      _scalf_wait_groups "$((grace + 20))" "$start" || true
    fi
  fi
  # Reap (bash keeps the exit statuses); the processes are already gone.
  for pid in "${SCALF_CHILD_PIDS[@]}"; do wait "$pid" 2>/dev/null || true; done
  SCALF_CHILD_PIDS=()
  SCALF_CHILD_NAMES=()
  return "$rc"
}
