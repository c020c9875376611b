# Source this file (bash): `source env.sh`. It activates .venv, sources the colcon
# workspace and keeps DDS on loopback. Run `make setup` first (make demo / make test do).
_gd_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
case $- in *u*) _gd_nounset=1; set +u ;; *) _gd_nounset= ;; esac  # colcon's setup.bash reads unset variables
if [ ! -f "$_gd_root/.venv/bin/activate" ] || [ ! -f "$_gd_root/install/setup.bash" ]; then
  echo "env.sh: no environment yet; run 'make setup' in $_gd_root first" >&2
  [ -n "$_gd_nounset" ] && set -u
  return 1 2>/dev/null || exit 1
fi
# shellcheck disable=SC1091
source "$_gd_root/.venv/bin/activate"
export AMENT_PREFIX_PATH="$_gd_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$_gd_root/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
# shellcheck disable=SC1091
source "$_gd_root/install/setup.bash"
# The rclpy wheels find their shared libraries by re-executing Python with LD_LIBRARY_PATH
# set; setting it once here saves that re-exec in every process.
_gd_site="$_gd_root/.venv/lib/python3.11/site-packages"
_gd_libs="$_gd_root/.venv/lib"
for _d in "$_gd_site"/ros_*.libs; do [ -d "$_d" ] && _gd_libs="$_gd_libs:$_d"; done
export LD_LIBRARY_PATH="$_gd_libs${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
export _ROS_WHEELS_BOOTSTRAP_COMPLETE=1
# DDS never leaves loopback. A domain of our own unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( $(printf '%s' "$USER$_gd_root" | cksum | cut -d' ' -f1) % 90 + 10 ))}"
export MUJOCO_GL="${MUJOCO_GL:-egl}"
export GLOCDIFF_ROOT="$_gd_root"
[ -n "$_gd_nounset" ] && set -u
unset _gd_site _gd_libs _d _gd_nounset
