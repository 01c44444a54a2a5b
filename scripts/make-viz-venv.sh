#!/bin/bash
# Makes the venv the MCAP writer runs in (scripts/write_mcap.py, prenav_replay/prenav_sim
# --mcap, the test test/viz/test_mcap.py): the Python `mcap` library from PyPI, nothing else.
#
#   scripts/make-viz-venv.sh [VENV]     (default: .venv-viz at the source root)
#
# The apps look for VENV/bin/python at .venv-viz (or $PRENAV_VIZ_PYTHON, or --mcap-python).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
venv="${1:-$root/.venv-viz}"
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check "mcap>=1.2,<2"
"$venv/bin/python" -c "import mcap; print('mcap', mcap.__version__, 'in', '$venv')"
