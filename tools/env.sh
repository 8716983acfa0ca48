# Source (do not execute) after tools/bootstrap.sh: puts the venv, the catkin devel space and an
# in-tree ROS_HOME into the environment. Safe under `set -u`.
CROPROW_REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export CROPROW_REPO
# The venv first (its python is /usr/bin/python3 with the venv's numpy/opencv/torch), then the
# Debian system: never the pyenv python3.
export PATH="$CROPROW_REPO/.venv/bin:/usr/bin:/bin:/usr/sbin:/sbin${PATH:+:$PATH}"
export ROS_HOME="$CROPROW_REPO/.ws/ros_home"
export ROS_LOG_DIR="$ROS_HOME/log"
mkdir -p "$ROS_LOG_DIR"
if [ -f "$CROPROW_REPO/.ws/devel/setup.bash" ]; then
  _croprow_u=$([[ $- == *u* ]] && echo 1 || true)
  set +u
  # shellcheck disable=SC1091
  source "$CROPROW_REPO/.ws/devel/setup.bash"
  [ -n "$_croprow_u" ] && set -u
  unset _croprow_u
fi
