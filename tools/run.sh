#!/usr/bin/env bash
# Run a command inside the project's environment: venv + colcon overlay + safe network defaults.
set -eo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
[ -f "$ROOT/ros_ws/install/setup.bash" ] || "$ROOT/tools/bootstrap.sh"
# setup.bash reads unset variables; source it before `set -u` style strictness matters.
source "$ROOT/ros_ws/install/setup.bash"
export PATH="$ROOT/.venv/bin:$PATH"
export VIRTUAL_ENV="$ROOT/.venv"
# Nothing leaves this machine unless the user opts in.
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
# Rerun reads its analytics switch from $XDG_CONFIG_HOME/rerun/analytics.json: keep a project-local one, off.
if [ -z "${KNIT_KEEP_XDG:-}" ]; then
  export XDG_CONFIG_HOME="$ROOT/.venv/config"
  mkdir -p "$XDG_CONFIG_HOME/rerun"
  # A partial file is overwritten by rerun with analytics ON; let rerun write a complete one.
  grep -q '"analytics_enabled": *false' "$XDG_CONFIG_HOME/rerun/analytics.json" 2>/dev/null \
    || "$ROOT/.venv/bin/rerun" analytics disable >/dev/null 2>&1 || true
fi
exec "$@"
