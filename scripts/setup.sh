#!/usr/bin/env bash
# Idempotent bootstrap of the SCalf stack.
#  - With /opt/ros/jazzy present: a venv on top of the system Python (--system-site-packages)
#    with only the non-ROS dependencies; ROS comes from the native install.
#  - Without it: a venv with the pinned ROS 2 Jazzy PyPI wheels (rmw_fastrtps) as well, and the
#    wheels' CMake export files pointed at this machine's Python and numpy include folders.
# Then `colcon build` in ros2_ws/ of src/, and without the native install of vendor/ too (the
# interface packages the wheels lack: tf2_msgs). A second run with nothing changed takes a few
# seconds.
# Environment: SCALF_VENV (default <repo>/.venv), SCALF_FORCE_BUILD=1 to rebuild.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${SCALF_VENV:-$ROOT/.venv}"
WS="$ROOT/ros2_ws"
PY="${PYTHON:-python3}"
log() { printf '[setup] %s\n' "$*"; }

native=0
if [ -f /opt/ros/jazzy/setup.bash ]; then
  native=1
  # shellcheck disable=SC1091
  set +u; source /opt/ros/jazzy/setup.bash; set -u
  log "using the native ROS 2 Jazzy install in /opt/ros/jazzy"
fi

# 1. The venv and its pinned packages (skipped when the requirement files did not change).
if [ ! -x "$VENV/bin/python" ]; then
  log "creating venv $VENV"
  if [ "$native" = 1 ]; then "$PY" -m venv --system-site-packages "$VENV"; else "$PY" -m venv "$VENV"; fi
fi
req_files=("$ROOT/scripts/requirements.txt")
[ "$native" = 1 ] || req_files+=("$ROOT/scripts/requirements-ros.txt")
want="$(cat "${req_files[@]}" | sha256sum | cut -d' ' -f1)-native$native"
stamp="$VENV/.scalf-requirements"
if [ "$(cat "$stamp" 2>/dev/null)" != "$want" ]; then
  log "installing pinned Python packages (a few minutes the first time)"
  pip_args=()
  for f in "${req_files[@]}"; do pip_args+=(-r "$f"); done
  "$VENV/bin/python" -m pip install --disable-pip-version-check -q "${pip_args[@]}"
  echo "$want" > "$stamp"
else
  log "Python packages up to date"
fi

# 2. The wheels hard-code the manylinux build's Python in their CMake exports: fix them.
if [ "$native" = 0 ]; then
  py_inc="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  np_inc="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
  mapfile -t bad < <(grep -rlE '/opt/python/cp311-cp311' "$VENV/share"/*/cmake 2>/dev/null || true)
  if [ "${#bad[@]}" -gt 0 ]; then
    log "pointing ${#bad[@]} CMake export files at $py_inc and $np_inc"
    sed -i \
      -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$np_inc#g" \
      -e "s#/opt/python/cp311-cp311/include/python3.11#$py_inc#g" \
      "${bad[@]}"
  fi
fi

# 3. colcon build of the workspace, when a source file changed since the last build.
# Without the native install, vendor/ too: a native install has its own tf2_msgs and keeps it.
src_dirs=("$ROOT/src")
[ "$native" = 1 ] || src_dirs+=("$ROOT/vendor")
base_paths=()
for d in "${src_dirs[@]}"; do base_paths+=("../$(basename "$d")"); done
build_want="$(for d in "${src_dirs[@]}"; do printf '%s: %s\n' "$(basename "$d")" "$(ls "$d" | tr '\n' ' ')"; done)"
build_stamp="$WS/install/.scalf-build-stamp"
need_build=0
if [ "${SCALF_FORCE_BUILD:-0}" = 1 ] || [ ! -f "$build_stamp" ]; then
  need_build=1
elif [ -n "$(find "${src_dirs[@]}" -newer "$build_stamp" -print -quit)" ] \
  || [ "$(cat "$build_stamp")" != "$build_want" ]; then
  need_build=1
fi
if [ "$need_build" = 1 ]; then
  log "colcon build in $WS"
  (
    mkdir -p "$WS/log"
    cd "$WS"
    # shellcheck disable=SC1091
    set +u; source "$VENV/bin/activate"; set -u
    if [ "$native" = 0 ]; then
      export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
      export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
      export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
      export LD_LIBRARY_PATH="$VENV/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
    fi
    export COLCON_DEFAULTS_FILE="$WS/colcon_defaults.yaml"
    export COLCON_HOME="$WS/.colcon"
    export PYTHONWARNINGS="ignore:setup.py install is deprecated,ignore:easy_install command is deprecated"
    colcon build --base-paths "${base_paths[@]}" --cmake-args "-DPython3_EXECUTABLE=$VENV/bin/python" \
      > "$WS/log/last_build.txt" 2>&1 || { cat "$WS/log/last_build.txt"; exit 1; }
  ) || { log "colcon build FAILED (output above)"; exit 1; }
  printf '%s\n' "$build_want" > "$build_stamp"
else
  log "workspace up to date"
fi
log "done. Use: source scripts/env.sh"
