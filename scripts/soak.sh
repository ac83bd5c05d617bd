#!/usr/bin/env bash
# Soak benchmark (issue 20; scripts/soak.py has the details): 30 min of lockstep sim time of
# the whole graph over ROS with the recorder, gait switches every 30 s and random pushes;
# reports falls, RSS growth per node and messages in the bag against ticks.
#   scripts/soak.sh [--minutes 30] [--seed 0] [--period 30] [--out out/soak]
# A benchmark, not a test: about twice its sim time on 2 cores; run it on an idle machine.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
"$ROOT/scripts/setup.sh" >"${TMPDIR:-/tmp}/scalf_soak_setup.log" 2>&1 || {
  echo "soak.sh: set-up failed; see ${TMPDIR:-/tmp}/scalf_soak_setup.log" >&2; exit 2; }
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec python "$ROOT/scripts/soak.py" "$@"
