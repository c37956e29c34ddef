#!/usr/bin/env bash
# One idempotent set-up on a fresh Debian 12 / CPython 3.11 machine with no ROS:
#   Debian packages -> .venv with pinned wheels -> CMake path fix -> colcon build into ros_ws/.
# Each stage is skipped when its inputs are unchanged, so a re-run with nothing changed takes seconds.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
VENV=$ROOT/.venv
STAMPS=$VENV/.knit-stamps
PY=${PYTHON:-python3}
say() { printf '\033[1mbootstrap:\033[0m %s\n' "$*"; }

# 1. Debian packages: only what is missing, only where we may install.
# iproute2: the across-hosts test's network namespaces; nftables: random loss in `knit bench hosts`.
debs=(xvfb xauth mesa-vulkan-drivers cmake g++ make iproute2 nftables)
missing=()
for p in "${debs[@]}"; do dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "ok installed" || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    say "apt-get install ${missing[*]}"
    apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "${missing[@]}" >/dev/null
  else
    say "missing Debian packages (install them yourself): ${missing[*]}"
  fi
fi

# 2. Virtual environment with pinned wheels.
[ -x "$VENV/bin/python" ] || { say "creating $VENV"; "$PY" -m venv "$VENV"; }
mkdir -p "$STAMPS"
want=$(cat requirements.txt constraints.txt | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMPS/pip" 2>/dev/null)" != "$want" ]; then
  say "pip install -r requirements.txt -c constraints.txt (first run: a few minutes)"
  "$VENV/bin/pip" install -q --disable-pip-version-check -r requirements.txt -c constraints.txt
  "$VENV/bin/pip" check
  echo "$want" > "$STAMPS/pip"
fi

# 3. The ROS wheels' CMake exports name the wheel build host's Python; point them at ours.
pyinc=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
npinc=$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')
bad=$(grep -l '/opt/python/cp311-cp311' "$VENV"/share/*/cmake/*.cmake 2>/dev/null || true)
if [ -n "$bad" ]; then
  say "fixing Python include paths in $(echo "$bad" | wc -l) CMake export files"
  echo "$bad" | xargs sed -i \
    -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$npinc#g" \
    -e "s#/opt/python/cp311-cp311/include/python3.11#$pyinc#g"
fi

# 4. colcon build of src/ into ros_ws/ (symlink-install: editing Python sources needs no rebuild).
inputs=$(find src -name package.xml -o -name setup.py -o -name setup.cfg -o -name CMakeLists.txt \
         -o -name '*.msg' -o -name '*.srv' -o -path '*/resource/*' | sort)
want=$(cat $inputs | sha256sum | cut -d' ' -f1)-$(echo "$inputs" | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMPS/colcon" 2>/dev/null)" != "$want" ] || [ ! -f ros_ws/install/setup.bash ]; then
  say "colcon build (ros_ws/)"
  (
    export PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    mkdir -p ros_ws && cd ros_ws
    colcon build --base-paths ../src --symlink-install \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      --event-handlers console_cohesion- summary+ 2>&1 | grep -v "has no local_setup" || exit "${PIPESTATUS[0]}"
  )
  echo "$want" > "$STAMPS/colcon"
fi
say "ready: source ros_ws/install/setup.bash"
