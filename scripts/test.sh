#!/usr/bin/env bash
# README command 2: set everything up if needed (scripts/setup.sh), then run the whole pytest
# suite (unit tests of the cores, lint, integration tests that start real nodes with ros2 run).
# Extra arguments go to pytest, e.g. `scripts/test.sh -k vmc -x`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
cd "$ROOT"
# With no test path among the arguments the suite runs in two phases: tests/unit (the cores
# and the in-process harness, one thread each) on every core with pytest-xdist, then
# tests/integration one test at a time (each starts a graph that uses both cores). With
# paths, one pytest run of them. SCALF_TEST_WORKERS sets the unit phase's workers.
paths=0
for a in "$@"; do
  case "$a" in -*) ;; *) if [ -e "${a%%::*}" ]; then paths=1; fi ;; esac
done
set +e
if [ "$paths" = 1 ]; then
  python -m pytest "$@"
  rc=$?
  ran=$([ "$rc" = 5 ] && echo 0 || echo 1)
else
  # the cores this process may use (nproc would follow env.sh's OMP_NUM_THREADS=1)
  workers="${SCALF_TEST_WORKERS:-$(python -c 'import os; print(len(os.sched_getaffinity(0)))')}"
  echo "scripts/test.sh: phase 1 of 2: tests/unit on $workers workers"
  t0=$(date +%s)
  python -m pytest -n "$workers" --dist load tests/unit "$@"
  rc_unit=$?
  t1=$(date +%s)
  echo "scripts/test.sh: phase 2 of 2: tests/integration, one test at a time"
  python -m pytest tests/integration "$@"
  rc_int=$?
  t2=$(date +%s)
  echo "scripts/test.sh: tests/unit exit $rc_unit in $((t1 - t0)) s, tests/integration exit" \
    "$rc_int in $((t2 - t1)) s, $((t2 - t0)) s in all"
  ran=$([ "$rc_unit" = 5 ] && [ "$rc_int" = 5 ] && echo 0 || echo 1)
  rc=0
  for r in "$rc_unit" "$rc_int"; do
    if [ "$r" != 0 ] && [ "$r" != 5 ] && [ "$rc" = 0 ]; then rc=$r; fi
  done
fi
set -e
if [ "$ran" = 0 ]; then
  echo "scripts/test.sh: pytest collected no tests: that is a failure" >&2
  exit 1
fi
exit "$rc"
