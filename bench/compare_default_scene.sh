#!/usr/bin/env bash
# The default scene on this tree's engine and on another checkout's (e.g. the engine before the rewrite), one
# after the other in the same run: real-time factor and RMS error against each engine's own converged reference.
# Usage: tools/run.sh bench/compare_default_scene.sh BASELINE_CHECKOUT [--T 1]
#   (a baseline checkout: git worktree add /tmp/base 6c98839)
set -euo pipefail
base=$1; shift
here=$(cd "$(dirname "$0")" && pwd)
echo "== this tree"; python "$here/bench_default_scene.py" "$@"
echo "== baseline $base"
PYTHONPATH="$base/src/knit_sim:$base/src/knit_spline:$base/src/knit_geometry:$base/src/knit_topology:${PYTHONPATH:-}" \
  python "$here/bench_default_scene.py" "$@"
