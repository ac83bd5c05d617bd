#!/usr/bin/env bash
# README command 1: set up if needed, then the showcase scenario (scenarios/showcase.yaml,
# docs/scenarios.md) on the full ROS graph in lockstep: stand -> trot -> automatic flying
# trot at 2.5 m/s -> a 60 kg pendulum strikes the running robot from the left -> back to
# trot. Prints progress in sim time, a summary table (segments and checks) and where the
# bag, the plots and the video are.
#   OUT=DIR          output directory (default out/demo)
#   DEMO_VIDEO=0     skip the video (rendering takes about 0.1 s a frame, 260 frames)
#   ROS_DOMAIN_ID    default 42
# Exit status: that of scripts/run_scenario.sh (0 when every check passed).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
t0=$(date +%s)
"$ROOT/scripts/setup.sh"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
OUT="${OUT:-$ROOT/out/demo}"
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-42}"
args=(--out "$OUT" --progress 1)
[ "${DEMO_VIDEO:-1}" = 0 ] || args+=(--video)
echo "[demo] showcase: 13 s of sim time in lockstep (wall time depends on the machine's load)"
set +e
python -m scalf_tools.operator.scenario_run "$ROOT/scenarios/showcase.yaml" "${args[@]}"
rc=$?
set -e
echo "[demo] done in $(( $(date +%s) - t0 )) s (set-up included), exit status $rc"
echo "[demo]   bag:    $OUT/bag            (scripts/analyze.sh, scripts/replay.sh)"
echo "[demo]   report: $OUT/report.json"
echo "[demo]   plots:  $OUT/scenario.png $OUT/foot_forces.png $OUT/attitude.png ..."
if [ -f "$OUT/video.mp4" ]; then
  echo "[demo]   video:  $OUT/video.mp4"
elif [ "${DEMO_VIDEO:-1}" = 0 ]; then
  echo "[demo]   video:  skipped (DEMO_VIDEO=0)"
else
  echo "[demo]   video:  none (see video_note in the report)"
fi
exit "$rc"
