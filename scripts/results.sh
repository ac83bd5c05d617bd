#!/usr/bin/env bash
# docs/results.md from the scenario reports (scalf_tools.evaluation.results): paper figure vs ours for
# every paper scenario, with the plots copied to docs/results/<scenario>/.
#   scripts/results.sh [--run [NAME...]] [--reports DIR]
#   --run [NAME...]  first run the scenarios (default: all of them, one after the other) with
#                    scripts/run_scenario.sh scenarios/NAME.yaml --out DIR/NAME
#   --reports DIR    where the reports are / go (default out/scenarios)
# A failing scenario does not stop the others; the document shows it as FAIL.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
reports="$ROOT/out/scenarios" run=0 names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --run) run=1; shift
           while [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; do names+=("$1"); shift; done ;;
    --reports) reports="$2"; shift 2 ;;
    -h|--help) sed -n '2,/^[^#]/{/^#/s/^# \{0,1\}//p}' "$0"; exit 0 ;;
    *) echo "results.sh: unknown option '$1'" >&2; exit 2 ;;
  esac
done
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
if [ "$run" = 1 ]; then
  if [ "${#names[@]}" = 0 ]; then
    mapfile -t names < <(python -c \
      'from scalf_tools.evaluation.results import PAPER_SCENARIOS as s; print("\n".join(s))')
  fi
  for n in "${names[@]}"; do
    echo "[results] running $n"
    python -m scalf_tools.operator.scenario_run "$ROOT/scenarios/$n.yaml" --out "$reports/$n" \
      --progress 5 || echo "[results] $n exited with status $?"
  done
fi
cd "$ROOT"
exec python -m scalf_tools.evaluation.results --reports "$reports" --doc "$ROOT/docs/results.md"
