# Source this file (bash) to enter the soft_arm environment: venv + colcon workspace overlay.
#   source scripts/env.sh
_soft_arm_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
_soft_arm_venv="${SOFT_ARM_VENV:-$_soft_arm_root/.venv}"
if [ ! -f "$_soft_arm_venv/bin/activate" ] || [ ! -f "$_soft_arm_root/ros2_ws/install/setup.bash" ]; then
  echo "soft_arm is not set up: run scripts/setup.sh (or make setup) first" >&2
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_soft_arm_venv/bin/activate"
export AMENT_PREFIX_PATH="$_soft_arm_venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# colcon's setup.bash chains to the venv prefix, which has no local_setup: silence that note.
# shellcheck disable=SC1091
source "$_soft_arm_root/ros2_ws/install/setup.bash" 2>/dev/null
# Set the library path the ros_wheels_bootstrapper would set, so Python starts without re-exec.
_soft_arm_site="$(echo "$_soft_arm_venv"/lib/python3.*/site-packages)"
for _d in "$_soft_arm_venv/lib" "$_soft_arm_site"/ros_*.libs; do
  case ":${LD_LIBRARY_PATH:-}:" in *":$_d:"*) ;; *) LD_LIBRARY_PATH="$_d${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}" ;; esac
done
export LD_LIBRARY_PATH _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
unset _d _soft_arm_site
export RMW_IMPLEMENTATION="${RMW_IMPLEMENTATION:-rmw_fastrtps_cpp}"
# Keep DDS discovery on this machine unless the user asks otherwise.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# The executables of our packages (install/<pkg>/lib/<pkg>, where `ros2 run` looks) on PATH, so that
# `soft_arm_bag`, `replay`, `launch_graph`, ... run by name as the README shows them.
for _d in "$_soft_arm_root"/ros2_ws/install/soft_arm_*/lib/soft_arm_*; do
  case ":$PATH:" in *":$_d:"*) ;; *) [ -d "$_d" ] && PATH="$_d:$PATH" ;; esac
done
export PATH
unset _d
export SOFT_ARM_ROOT="$_soft_arm_root"
unset _soft_arm_root _soft_arm_venv
