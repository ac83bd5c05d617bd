#!/usr/bin/env bash
# docs/results.md from the scenario reports (scalf_tools.evaluation.results): paper figure vs ours for
# every paper scenario, with the plots copied to docs/results/<scenario>/.
#   scripts/results.sh [--run [NAME...]] [--reports DIR] [--realistic DIR]
#   --run [NAME...]  first run the scenarios (default: all of them, one after the other) with
#                    scripts/run_scenario.sh scenarios/NAME.yaml --out DIR/NAME, and each in
#                    the in-process harness with the realistic profile, seeds 0 1 2
#                    (python -m scalf_tools.scenario.inprocess_run ... --out RDIR/NAME)
#   --reports DIR    where the reports are / go (default out/scenarios)
#   --realistic RDIR where the realistic in-process runs are / go (default out/realistic)
# A failing scenario does not stop the others; the document shows it as FAIL.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
reports="$ROOT/out/scenarios" realistic="$ROOT/out/realistic" run=0 names=()
while [ $# -gt 0 ]; do
  case "$1" in
    --run) run=1; shift
           while [ $# -gt 0 ] && [ "${1#--}" = "$1" ]; do names+=("$1"); shift; done ;;
    --reports) reports="$2"; shift 2 ;;
    --realistic) realistic="$2"; shift 2 ;;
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
    echo "[results] running $n in-process, realistic profile, seeds 0 1 2"
    python -m scalf_tools.scenario.inprocess_run "$ROOT/scenarios/$n.yaml" --profile realistic \
      --seed 0 1 2 --out "$realistic/$n" --progress 0 \
      || echo "[results] $n (realistic) exited with status $?"
  done
fi
cd "$ROOT"
exec python -m scalf_tools.evaluation.results --reports "$reports" --realistic "$realistic" \
  --doc "$ROOT/docs/results.md"
