#!/usr/bin/env bash
# Benchmark of the realtime mode: for each control rate, bring the graph up in realtime
# (scripts/bringup.sh), trot it (scalf_tools bench_realtime: trot request, --vx), and measure
# the missed control deadlines over --duration s of wall time from the sim's counters
# (/sim/realtime_stats; a deadline is met when the sim steps each period with the command
# answering the tick it published one period before). Prints one line per rate and a table.
# A measurement, not a test: exit 0 whenever it could measure.
#   scripts/bench_realtime.sh [--rates "500 250 200 100"] [--duration S] [--vx M_PER_S]
#                             [--settle S] [--out DIR] [--domain ID]
#   --rates LIST   control rates to measure, in this order (default "500 250 200 100")
#   --duration S   measured window of trot [s wall] (default 30)
#   --vx V         forward command during the trot [m/s] (default 0.5)
#   --settle S     wait after the trot is reported, before the window [s] (default 3)
#   --out DIR      logs and results (default out/bench_realtime)
#   --domain ID    ROS_DOMAIN_ID (default: $ROS_DOMAIN_ID, else 77)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
S="$ROOT/scripts"
usage() { sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit "${1:-0}"; }
need() { [ $# -ge 2 ] && [ -n "$2" ] || { echo "bench_realtime.sh: $1 needs a value" >&2; exit 2; }; }
rates="500 250 200 100" duration=30 vx=0.5 settle=3 out="$ROOT/out/bench_realtime"
while [ $# -gt 0 ]; do
  case "$1" in
    --rates) need "$@"; rates="$2"; shift 2 ;;
    --duration) need "$@"; duration="$2"; shift 2 ;;
    --vx) need "$@"; vx="$2"; shift 2 ;;
    --settle) need "$@"; settle="$2"; shift 2 ;;
    --out) need "$@"; out="$2"; shift 2 ;;
    --domain) need "$@"; export ROS_DOMAIN_ID="$2"; shift 2 ;;
    -h|--help) usage 0 ;;
    *) echo "bench_realtime.sh: unknown option '$1'" >&2; usage 2 >&2 ;;
  esac
done
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-77}"
# shellcheck disable=SC1091
source "$S/env.sh"
SCALF_TAG="[bench]"
# shellcheck disable=SC1091
source "$S/lib/procs.sh"
trap 'scalf_stop_all 10 || true' EXIT
trap 'exit 130' INT TERM
mkdir -p "$out"
float() { case "$1" in *.*) echo "$1" ;; *) echo "$1.0" ;; esac; }
echo "[bench] $(getconf _NPROCESSORS_ONLN) CPUs, load average $(cut -d' ' -f1-3 /proc/loadavg);" \
     "ROS_DOMAIN_ID=$ROS_DOMAIN_ID; ${duration} s of trot at vx $vx per rate"
for rate in $rates; do
  logs="$out/$rate"
  rm -rf "$logs"
  mkdir -p "$logs"
  scalf_spawn bringup "$logs/bringup.log" "$S/bringup.sh" --rate "$rate" --logs "$logs"
  rc=0
  ros2 run scalf_tools bench_realtime --ros-args -p "duration:=$(float "$duration")" \
    -p "graph_pid:=$SCALF_LAST_PID" \
    -p "vx:=$(float "$vx")" -p "settle:=$(float "$settle")" -p "output:=$logs/result.json" \
    2>&1 | tee "$logs/bench.log" | sed "s/^\[bench\]/[bench] $rate Hz:/" || rc=$?
  scalf_stop_all 10 || true
  grep -h "realtime totals" "$logs/sim.log" | sed "s/^/[bench] $rate Hz: /" || true
  [ "$rc" = 0 ] || echo "[bench] $rate Hz: no measurement (see $logs)" >&2
done
echo
echo "[bench] rate_hz  missed_%  missed/periods  one_tick_late  not_stepped  x_realtime" \
     " rtt_p50_ms  rtt_p99_ms(worst s)  dist_m  min_z_m"
for rate in $rates; do
  f="$out/$rate/result.json"
  [ -f "$f" ] || { echo "[bench] $rate  (no result)"; continue; }
  python - "$rate" "$f" <<'EOF'
import json, sys
r = json.load(open(sys.argv[2]))
if "error" in r:
    print(f"[bench] {sys.argv[1]:>7}  error: {r['error']}")
else:
    print(f"[bench] {sys.argv[1]:>7}  {r['missed_percent']:8.2f}  "
          f"{r['missed']:>6}/{r['periods']:<7}  {r['one_tick_late']:>13}  "
          f"{r['not_stepped']:>11}  {r['realtime_factor']:>10}  "
          f"{r['latency_ms_p50_median']!s:>10}  {r['latency_ms_p99_worst_second']!s:>19}  "
          f"{r['distance_m']!s:>6}  {r['min_height_m']!s:>7}")
EOF
done
