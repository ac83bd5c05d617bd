#!/usr/bin/env bash
# Run a sweep (docs/robustness_maps.md): a base scenario's points over its axes, each in the
# in-process harness, on Dask distributed (a local cluster of one worker per core, or an
# existing cluster with --address tcp://HOST:8786).
#   scripts/sweep.sh SWEEP.yaml --out DIR [--address ADDR] [--workers N]
# Writes DIR/rows.csv as points finish, then DIR/map_*.png, DIR/summary.md and
# DIR/summary.json. A re-run with the same DIR skips the finished points. Exit status: 0
# every point ran, 1 some points are error rows, 2 a bad sweep file or option, 3 the engine
# failed. Sets itself up on first use, and installs dask.distributed into the venv on the
# first sweep (the README's two commands do not need it).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
case "${1:-}" in -h|--help|"") sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;; esac
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
if ! python -c "import distributed" 2>/dev/null; then
  req="$(python -c 'from scalf_tools.sweep.engine import DASK_REQUIREMENT as r; print(r)')"
  echo "scripts/sweep.sh: installing $req into the venv (first sweep)" >&2
  python -m pip install --quiet "$req" || {
    echo "scripts/sweep.sh: could not install $req (pip failed above)" >&2; exit 3; }
fi
exec python -m scalf_tools.sweep.cli "$@"
