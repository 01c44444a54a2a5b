#!/usr/bin/env bash
# Issue 21: the Python package as a user gets it. A fresh venv, the current NumPy from PyPI, the
# wheel built from this tree by pyproject.toml (scikit-build-core, pybind11 from PyPI; only the
# library and the module, 2 jobs) and installed, then test/python/test_prenav.py against the
# INSTALLED package, from a folder outside the source tree (the tests find their data beside
# themselves). Exits non-zero on any failure.
#
#   scripts/python-wheel-test.sh
#
# PYTHON (default python3) picks the interpreter of the venv; CMAKE_BUILD_PARALLEL_LEVEL
# (default 2) the build's jobs; PRENAV_WHEEL_BUILD_DIR the build folder (below). Needs the network to reach PyPI (numpy, the build requirements).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
python="${PYTHON:-python3}"
export CMAKE_BUILD_PARALLEL_LEVEL="${CMAKE_BUILD_PARALLEL_LEVEL:-2}"
# Nothing from a build tree or a user's settings: the installed package on its own.
unset PYTHONPATH PRENAV_CONFIG_DIR PRENAV_SHADER_DIR
work="$(mktemp -d "${TMPDIR:-/tmp}/prenav-wheel.XXXXXX")"
trap 'rm -rf "$work"' EXIT

"$python" -m venv "$work/venv"
pip=("$work/venv/bin/python" -m pip --disable-pip-version-check)
py="$work/venv/bin/python"
"${pip[@]}" install -q numpy

start=$SECONDS
# PRENAV_WHEEL_BUILD_DIR: scikit-build-core's build folder (default: a temporary one). CI puts
# it beside build/ in the tree, so that with ccache (CCACHE_BASEDIR the tree) the library's
# sources compile with the same relative paths as build/'s did and are cache hits.
settings=()
if [[ -n "${PRENAV_WHEEL_BUILD_DIR:-}" ]]; then
  settings=(--config-settings=build-dir="$PRENAV_WHEEL_BUILD_DIR")
fi
"${pip[@]}" wheel -q --no-deps -w "$work/wheelhouse" "${settings[@]}" "$root"
echo "python-wheel-test: wheel built in $((SECONDS - start)) s:" "$work"/wheelhouse/*.whl
"${pip[@]}" install -q "$work"/wheelhouse/prenav-*.whl

cd "$work"
"$py" - <<'PY'
import os, sys
import numpy, prenav
from prenav import _prenav
pkg = os.path.dirname(prenav.__file__)
assert pkg.startswith(sys.prefix), f"prenav imported from {pkg}, not from the venv {sys.prefix}"
for f in ("py.typed", "_prenav.pyi", "share/prenav/config/imu", "share/prenav/shaders",
          "share/prenav/assets/kc135r.yaml"):
    assert os.path.exists(os.path.join(pkg, f)), f"the installed package has no {f}"
# The package's own presets and shaders come first (io::config_dirs / shader_dirs).
dirs = _prenav._data_dirs()
for kind in ("config", "shaders"):
    first = os.path.realpath(dirs[kind][0])
    assert first == os.path.realpath(os.path.join(pkg, "share", "prenav", kind)), (kind, dirs)
print(f"python-wheel-test: prenav {prenav.__version__} (pybind11 {prenav.pybind11_version}) "
      f"from {pkg}, NumPy {numpy.__version__}")
PY
PRENAV_TEST_OUTPUT="$work/test_output" "$py" "$root/test/python/test_prenav.py" -v
