# shellcheck shell=bash
# Source me: `source scripts/env.sh`. Gives a shell with the project venv, the ROS 2 Jazzy
# environment (native /opt/ros/jazzy when present, else the PyPI wheels in the venv) and the
# ros2_ws overlay. ROS_DOMAIN_ID is left to you; discovery and data stay on 127.0.0.1 unless you
# set ROS_AUTOMATIC_DISCOVERY_RANGE yourself (see below). Run scripts/setup.sh once first.
# The ROS and colcon set-up files use unset variables: relax `set -u` while sourcing them.
case $- in *u*) _scalf_nounset=1; set +u ;; *) _scalf_nounset=0 ;; esac
_scalf_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_scalf_venv="${SCALF_VENV:-$_scalf_root/.venv}"
if [ ! -x "$_scalf_venv/bin/python" ]; then
  echo "scripts/env.sh: no venv at $_scalf_venv; run scripts/setup.sh first" >&2
  if [ "$_scalf_nounset" = 1 ]; then set -u; fi
  return 1 2>/dev/null || exit 1
fi
if [ -f /opt/ros/jazzy/setup.bash ]; then
  # shellcheck disable=SC1091
  source /opt/ros/jazzy/setup.bash
fi
# shellcheck disable=SC1091
VIRTUAL_ENV_DISABLE_PROMPT=1 source "$_scalf_venv/bin/activate"
if [ ! -f /opt/ros/jazzy/setup.bash ]; then
  export AMENT_PREFIX_PATH="$_scalf_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
  export CMAKE_PREFIX_PATH="$_scalf_venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
  # What the wheels' bootstrapper would do in every new Python, done once here.
  _scalf_ld="$_scalf_venv/lib"
  for _d in "$_scalf_venv"/lib/python3.*/site-packages/ros_*.libs; do
    [ -d "$_d" ] && _scalf_ld="$_scalf_ld:$_d"
  done
  export LD_LIBRARY_PATH="$_scalf_ld${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
  export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
  export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
  unset _scalf_ld _d
fi
if [ -f "$_scalf_root/ros2_ws/install/local_setup.bash" ]; then
  # shellcheck disable=SC1091
  source "$_scalf_root/ros2_ws/install/local_setup.bash"
fi
# This host only, by default (what scalf_tools.dds_env gives the graphs it starts): with Fast
# DDS, the range SYSTEM_DEFAULT and scripts/fastdds_localhost.xml (UDPv4 on 127.0.0.1, no shared
# memory; that file says why); with another rmw, the range LOCALHOST. More than one host
# (docs/driving.md, "Two computers"): ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET gets, with Fast DDS,
# scripts/fastdds_subnet.xml (UDPv4 on every interface, no shared memory). A profile of your
# own is left alone (and without a range gets LOCALHOST); one of ours from an earlier source
# follows the range.
_scalf_profile="${FASTRTPS_DEFAULT_PROFILES_FILE:-}"
case "$_scalf_profile" in "$_scalf_root"/scripts/fastdds_*.xml) _scalf_profile="" ;; esac
if [ "${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}" = rmw_fastrtps_cpp ] && [ -z "$_scalf_profile" ]
then
  case "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" in
    SUBNET)
      export FASTRTPS_DEFAULT_PROFILES_FILE="$_scalf_root/scripts/fastdds_subnet.xml" ;;
    "" | SYSTEM_DEFAULT)
      export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
      export FASTRTPS_DEFAULT_PROFILES_FILE="$_scalf_root/scripts/fastdds_localhost.xml" ;;
    *) unset FASTRTPS_DEFAULT_PROFILES_FILE ;;   # LOCALHOST or OFF, as you set it
  esac
elif [ -z "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" ]; then
  export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi
unset _scalf_profile
# Single-threaded BLAS: the cores multiply tiny matrices, where OpenBLAS threads only cost CPU
# on 2 cores, and a threaded reduction order makes lockstep runs differ in the last bits.
export OPENBLAS_NUM_THREADS="${OPENBLAS_NUM_THREADS:-1}"
export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}"
export SCALF_ROOT="$_scalf_root"
# The real ros2cli where it exists, else our fallback (ros2 run through the ament index).
if ! command -v ros2 >/dev/null 2>&1; then
  export PATH="$_scalf_root/scripts/bin:$PATH"
fi
unset _scalf_root _scalf_venv
if [ "$_scalf_nounset" = 1 ]; then set -u; fi
unset _scalf_nounset
