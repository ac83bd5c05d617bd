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
set +e
python -m pytest "$@"
rc=$?
set -e
if [ "$rc" = 5 ]; then
  echo "scripts/test.sh: pytest collected no tests: that is a failure" >&2
  exit 1
fi
exit "$rc"
