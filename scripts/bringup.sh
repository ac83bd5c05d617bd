#!/usr/bin/env bash
# Start the whole graph (sim, estimator, vmc, gait_fsm, planner, state_publisher) with the
# per-node scripts, in realtime mode unless --lockstep, and optionally record it. Drive it with
# `ros2 run scalf_tools teleop_keyboard` from another terminal (same ROS_DOMAIN_ID).
#   scripts/bringup.sh [--lockstep] [--record DIR] [--world NAME] [--rate HZ] [--viewer]
#                      [--foxglove] [--foxglove-port N] [--logs DIR] [--domain ID] [--nice N]
#   --lockstep     the sim waits for every tick's command (reproducible, slower than real
#                  time on a loaded machine); default: realtime (wall-clock pacing)
#   --record DIR   record every topic to the MCAP bag DIR (must not exist; scripts/record.sh)
#   --world NAME   flat | slope | rough | pendulum | block (default flat)
#   --rate HZ      control rate of the sim and the controllers (default: 100 in realtime,
#                  the fastest this 2-core machine holds with < 1 % missed deadlines in
#                  every run, see docs/benchmarks.md; 500 in lockstep)
#   --viewer       MuJoCo passive viewer (needs a display)
#   --foxglove     live Foxglove view: the foxglove_bridge node on ws://127.0.0.1:8765
#                  (localhost only; scripts/foxglove_bridge.sh, docs/foxglove.md)
#   --foxglove-port N  its port (1-65535; implies --foxglove)
#   --logs DIR     node logs (default out/bringup)
#   --domain ID    ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 0)
#   --nice N       niceness of the nodes off the control loop's critical path (gait_fsm,
#                  planner, state_publisher, recorder, Foxglove bridge), so that sim -> estimator -> vmc ->
#                  sim gets a core first on a busy machine (default 10 in realtime, 0 in
#                  lockstep; 0-19)
# Ctrl-C (SIGINT), SIGTERM or SIGHUP stops every child: SIGINT to each, SIGTERM after 3.5 s,
# SIGKILL 1 s later, so all are gone within 5 s; the recorder finalizes the bag on SIGINT
# and on SIGTERM. It prints when each child was gone. Exit status 0 after a clean stop, 1
# when a node died on its own or needed SIGTERM/SIGKILL, 2 for bad options.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
S="$ROOT/scripts"
usage() { sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit "${1:-0}"; }
need() { [ $# -ge 2 ] && [ -n "$2" ] || { echo "bringup.sh: $1 needs a value" >&2; exit 2; }; }

mode=realtime record="" world="" rate="" viewer=0 logs="$ROOT/out/bringup" nice=""
foxglove=0 foxglove_port=8765
while [ $# -gt 0 ]; do
  case "$1" in
    --lockstep) mode=lockstep; shift ;;
    --realtime) mode=realtime; shift ;;
    --record) need "$@"; record="$2"; shift 2 ;;
    --world) need "$@"; world="$2"; shift 2 ;;
    --rate) need "$@"; rate="$2"; shift 2 ;;
    --viewer) viewer=1; shift ;;
    --foxglove) foxglove=1; shift ;;
    --foxglove-port) need "$@"; foxglove=1; foxglove_port="$2"; shift 2 ;;
    --logs) need "$@"; logs="$2"; shift 2 ;;
    --domain) need "$@"; export ROS_DOMAIN_ID="$2"; shift 2 ;;
    --nice) need "$@"; nice="$2"; shift 2 ;;
    -h|--help) usage 0 ;;
    *) echo "bringup.sh: unknown option '$1'" >&2; usage 2 >&2 ;;
  esac
done
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-0}"
if [ -z "$rate" ] && [ "$mode" = realtime ]; then
  rate=100
fi
if [ -z "$nice" ]; then
  if [ "$mode" = realtime ]; then nice=10; else nice=0; fi
fi
case "$nice" in
  ''|*[!0-9]*) echo "bringup.sh: --nice must be an integer 0-19, got '$nice'" >&2; exit 2 ;;
esac
[ "$nice" -le 19 ] || { echo "bringup.sh: --nice must be an integer 0-19, got '$nice'" >&2; exit 2; }
case "$foxglove_port" in
  ''|*[!0-9]*|0*) port_ok=0 ;;
  *) port_ok=1; [ "${#foxglove_port}" -le 5 ] && [ "$foxglove_port" -le 65535 ] || port_ok=0 ;;
esac
if [ "$port_ok" = 0 ]; then
  echo "bringup.sh: --foxglove-port must be an integer 1-65535, got '$foxglove_port'" >&2
  exit 2
fi
if [ -n "$record" ] && [ -e "$record" ]; then
  echo "bringup.sh: --record $record already exists" >&2
  exit 2
fi

# shellcheck disable=SC1091
source "$S/env.sh"
SCALF_TAG="[bringup]"
# shellcheck disable=SC1091
source "$S/lib/procs.sh"
if ! ros2 pkg prefix scalf_sim >/dev/null 2>&1; then
  echo "bringup.sh: the workspace is not built; run scripts/setup.sh first" >&2
  exit 2
fi
mkdir -p "$logs"

stop_signal=""
trap 'stop_signal=${stop_signal:-INT}' INT
trap 'stop_signal=${stop_signal:-TERM}' TERM
trap 'stop_signal=${stop_signal:-HUP}' HUP
trap 'scalf_stop_all 3.5 || true' EXIT

sim_args=("--$mode") ctl_rate=() vmc_args=()
[ -z "$world" ] || sim_args+=(--world "$world")
[ "$viewer" = 0 ] || sim_args+=(--viewer)
[ -z "$rate" ] || { sim_args+=(--rate "$rate"); ctl_rate=(--rate "$rate"); }
[ "$mode" = lockstep ] || vmc_args+=(--realtime)

echo "[bringup] ROS_DOMAIN_ID=$ROS_DOMAIN_ID, $mode, world ${world:-flat}," \
     "control ${rate:-500} Hz, off-path nodes at nice $nice; logs in $logs"
if [ -n "$record" ]; then
  scalf_spawn record "$logs/record.log" nice -n "$nice" "$S/record.sh" "$record"
  # The recorder polls the graph for topics: let it start before the sim publishes.
  for _ in $(seq 200); do
    grep -q "recording to" "$logs/record.log" 2>/dev/null && break
    [ -z "$(scalf_dead_children)" ] || break
    [ -z "$stop_signal" ] || break
    sleep 0.1 || true
  done
  echo "[bringup] recording to $record"
fi
if [ "$foxglove" = 1 ]; then
  scalf_spawn foxglove "$logs/foxglove.log" nice -n "$nice" "$S/foxglove_bridge.sh" \
    --port "$foxglove_port"
  # A port in use ends the bridge at once: the loop below then stops everything and shows
  # its log. It subscribes to topics as they appear, so the sim need not wait for it.
  for _ in $(seq 200); do
    grep -q "serving ws://" "$logs/foxglove.log" 2>/dev/null && break
    [ -z "$(scalf_dead_children)" ] || break
    [ -z "$stop_signal" ] || break
    sleep 0.1 || true
  done
  echo "[bringup] Foxglove: open ws://127.0.0.1:$foxglove_port with the layout" \
       "$(ros2 pkg prefix scalf_tools)/share/scalf_tools/config/foxglove_layout.json"
fi
scalf_spawn sim "$logs/sim.log" "$S/sim.sh" "${sim_args[@]}"
scalf_spawn estimator "$logs/estimator.log" "$S/estimator.sh" "${ctl_rate[@]}"
scalf_spawn vmc "$logs/vmc.log" "$S/vmc.sh" "${vmc_args[@]}" "${ctl_rate[@]}"
scalf_spawn gait_fsm "$logs/gait_fsm.log" nice -n "$nice" "$S/gait_fsm.sh" "${ctl_rate[@]}"
scalf_spawn planner "$logs/planner.log" nice -n "$nice" "$S/planner.sh"
scalf_spawn state_publisher "$logs/state_publisher.log" nice -n "$nice" "$S/state_publisher.sh"

status=0 running=0
while [ -z "$stop_signal" ]; do
  # A Ctrl-C to the process group also kills this command substitution's subshell (traps
  # are reset there), and under set -e its status 130 would end the script before the
  # orderly stop below (a CI run: exit 130): the loop's test sees stop_signal instead.
  dead="$(scalf_dead_children)" || dead=""
  if [ -n "$dead" ]; then
    for name in $dead; do
      echo "[bringup] $name exited on its own; the end of $logs/$name.log:" >&2
      tail -n 15 "$logs/$name.log" >&2 || true
    done
    status=1
    break
  fi
  if [ "$running" = 0 ] && grep -q "first command received" "$logs/sim.log" 2>/dev/null; then
    running=1
    echo "[bringup] running: the sim is stepping. Drive it from another terminal:"
    echo "[bringup]   source scripts/env.sh; ROS_DOMAIN_ID=$ROS_DOMAIN_ID ros2 run" \
         "scalf_tools teleop_keyboard"
    echo "[bringup] stop with Ctrl-C"
  fi
  sleep 0.2 || true  # a Ctrl-C kills the sleep too: not an error
done
[ -z "$stop_signal" ] || echo "[bringup] SIG$stop_signal: stopping every node"
scalf_stop_all 3.5 || status=1
echo "[bringup] stopped (s after the signal): ${SCALF_STOP_TIMES[*]}"
if [ -n "$record" ]; then
  if grep -q "^\[record\] closed" "$logs/record.log"; then
    grep "^\[record\] closed" "$logs/record.log"
  else
    echo "[bringup] the recorder did not report a closed bag; see $logs/record.log" >&2
    status=1
  fi
fi
exit "$status"
