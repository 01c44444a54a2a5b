#!/bin/bash
# Closed-loop approaches (issue 22): the receiver flown on prenav's estimate, on the truth and
# on the INS alone, in JSBSim. Creates the venv it needs (build/closed-loop-venv: Debian's
# python3 with its NumPy 1 and PyYAML, plus jsbsim from PyPI), then runs the ensemble driver:
#   scripts/closed-loop.sh config/scenarios/closed_loop_straight.yaml [--approaches N]
#       [--shard I/N] [--feeds prenav,truth,ins] [--out DIR] [--no-plots]
#   scripts/closed-loop.sh --merge DIR... --out DIR
# Needs the project's build of the Python module (cmake --build build --target prenav_python).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${PRENAV_BUILD_DIR:-$root/build}
venv=$build/closed-loop-venv
if [ ! -x "$venv/bin/python" ]; then
  /usr/bin/python3 -m venv --system-site-packages "$venv"
  "$venv/bin/pip" install --quiet "jsbsim==1.3.3"
fi
if [ ! -d "$build/python/prenav" ]; then
  echo "closed-loop: no Python module in $build/python (cmake --build build --target prenav_python)" >&2
  exit 2
fi
export PYTHONPATH="$build/python:$root/scripts${PYTHONPATH:+:$PYTHONPATH}"
exec "$venv/bin/python" -m closed_loop.ensemble "$@"
