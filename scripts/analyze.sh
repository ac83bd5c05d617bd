#!/usr/bin/env bash
# Analyse a recorded run: metrics.json and PNG plots (docs/recording.md).
#   scripts/analyze.sh BAG [--out DIR] [--no-plots] [--flight-threshold N] [--segment S]
# DIR defaults to <BAG>_analysis. Missing topics give null metrics with a reason; a truncated
# bag is read as far as it is intact. Needs no ROS graph.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# shellcheck disable=SC1091
source "$ROOT/scripts/env.sh"
exec python -m scalf_tools.evaluation.analyze "$@"
