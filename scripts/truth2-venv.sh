#!/usr/bin/env bash
# Creates the venv of the second truth generator (scripts/truth2/, README "A second truth
# generator") from PyPI: trimesh loads the tanker's mesh, embreex is its Embree ray engine,
# Pillow reads and writes the PNG frames, PyYAML the dataset's YAML, pytest runs its tests.
# Nothing of prenav is installed into it: the generator must share no code with the prediction.
#   scripts/truth2-venv.sh [VENV_DIR]   (default .venv-truth2 in the repository root)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${1:-$root/.venv-truth2}"
python="${PYTHON:-python3}"
if [[ ! -x "$venv/bin/python" ]]; then
  "$python" -m venv "$venv"
fi
"$venv/bin/pip" install --quiet --upgrade pip
"$venv/bin/pip" install --quiet \
  "numpy>=1.24" "trimesh>=4.0" "embreex>=2.17" "pillow>=9.4" "pyyaml>=6.0" "pytest>=7.0"
"$venv/bin/python" - <<'PY'
import embreex, numpy, trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector  # fails loudly without Embree
print(f"truth2 venv ready: numpy {numpy.__version__}, trimesh {trimesh.__version__}")
PY
echo "$venv"
