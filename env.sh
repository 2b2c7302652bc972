# Enter the iajr environment:   source env.sh
# (run scripts/setup once before). Activates .venv (ROS 2 Jazzy from wheels, colcon, our ros2
# command where no real one exists) and the colcon install space, after which
# `ros2 run iajr_sim sim_node ...` works.
# Safe to source from scripts with `set -u`: colcon's setup files read unset variables.
case $- in *u*) _iajr_had_u=1; set +u ;; *) _iajr_had_u=0 ;; esac
_iajr_root="$(cd "$(dirname "${BASH_SOURCE[0]:-$0}")" && pwd)"
if [ ! -f "$_iajr_root/install/setup.bash" ] || [ ! -x "$_iajr_root/.venv/bin/python" ]; then
  echo "iajr: not set up yet; run $_iajr_root/scripts/setup first" >&2
else
  # shellcheck disable=SC1091
  . "$_iajr_root/.venv/bin/activate"
  # The wheels leave AMENT_PREFIX_PATH unset; the ament index of the venv is the underlay.
  case ":${AMENT_PREFIX_PATH:-}:" in
    *":$_iajr_root/.venv:"*) ;;
    *) export AMENT_PREFIX_PATH="$_iajr_root/.venv${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}" ;;
  esac
  case ":${CMAKE_PREFIX_PATH:-}:" in
    *":$_iajr_root/.venv:"*) ;;
    *) export CMAKE_PREFIX_PATH="$_iajr_root/.venv${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}" ;;
  esac
  # shellcheck disable=SC1091
  . "$_iajr_root/install/setup.bash"
  # Faster DDS discovery without a ros2 daemon (see the file); a user's own profile wins.
  export FASTRTPS_DEFAULT_PROFILES_FILE="${FASTRTPS_DEFAULT_PROFILES_FILE:-$_iajr_root/tools/fastdds_profile.xml}"
  export IAJR_ROOT="$_iajr_root"
fi
[ "$_iajr_had_u" = 1 ] && set -u
unset _iajr_root _iajr_had_u
