#!/usr/bin/env bash
# The benchmarks of issue 12: print a table and write docs/benchmarks.md (scripts/bench.py
# has the details). Sets the workspace up on first use, and installs the benchmark-only QP
# solvers (DAQP, quadprog; --no-deps: they use the venv numpy) into .bench-deps/, never
# into the project venv.
#   scripts/bench.sh [--quick] [--no-profile] [--skip SECTIONS] [--out DIR] [--doc FILE]
#   --quick        500 Hz only, 10 s runs (a try of the script, about 4 min)
#   --no-profile   skip the profiled run
#   --skip LIST    comma list of: lockstep, realtime, qp, inprocess, profile
#   --out DIR      results, logs and bags (default out/bench)
#   --doc FILE     the Markdown report (default docs/benchmarks.md)
#   --merge        keep the skipped sections from the previous OUT/results.json
# The full run takes about 15-20 min on 2 cores. Run it on an otherwise idle machine: the
# graph uses both cores, and every figure states the load average it was measured at.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
"$ROOT/scripts/setup.sh" >"${TMPDIR:-/tmp}/scalf_bench_setup.log" 2>&1 || {
  echo "bench.sh: set-up failed; see ${TMPDIR:-/tmp}/scalf_bench_setup.log" >&2; exit 2; }
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
DEPS="$ROOT/.bench-deps"
if ! PYTHONPATH="$DEPS${PYTHONPATH:+:$PYTHONPATH}" python -c "import daqp, quadprog" \
    2>/dev/null; then
  echo "[bench] installing the benchmark-only solvers into $DEPS"
  python -m pip install --quiet --no-deps --target "$DEPS" daqp==0.11.0 quadprog==0.1.14
fi
export PYTHONPATH="$PYTHONPATH:$DEPS"
exec python "$ROOT/scripts/bench.py" "$@"
