#!/usr/bin/env bash
# The second truth generator's tests (test/truth2/, pytest) in its venv; ctest runs this as
# truth2_generator. Without the venv (scripts/truth2-venv.sh makes it from PyPI; CI does not)
# it exits 77, which ctest reports as skipped, and says why.
#   scripts/truth2-test.sh [PRENAV_SIM]   (the built prenav_sim, for the tests against prenav)
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="${TRUTH2_VENV:-$root/.venv-truth2}"
if [[ ! -x "$venv/bin/python" ]] || ! "$venv/bin/python" -c "import embreex, trimesh, pytest" 2>/dev/null; then
  echo "truth2-test: SKIPPED: no venv with trimesh, embreex and pytest at $venv (run scripts/truth2-venv.sh)"
  exit 77
fi
[[ $# -ge 1 ]] && export PRENAV_SIM="$1"
cd "$root"
exec "$venv/bin/python" -m pytest -q -p no:cacheprovider test/truth2
