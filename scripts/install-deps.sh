#!/usr/bin/env bash
# Installs every build, test and plotting dependency of prenav from Debian 12 packages.
# Idempotent; must run as root (or through sudo). Nothing is downloaded outside apt.
#
#   scripts/install-deps.sh              the build, the tests, the plots
#   scripts/install-deps.sh --robustness also clang and libFuzzer, for scripts/ci-robustness.sh
#                                        (the sanitizer build and the fuzz targets)
#   scripts/install-deps.sh --slurm      also Slurm and munge, for scripts/slurm-local-test.sh
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev
  libopencv-dev
  libassimp-dev
  libegl-dev libegl-mesa0 libgl1-mesa-dri libgl-dev libepoxy-dev
  libglm-dev
  libyaml-cpp-dev
  libgtest-dev libgmock-dev googletest
  libbenchmark-dev
  libcli11-dev
  libfmt-dev
  nlohmann-json3-dev
  python3 python3-numpy python3-matplotlib python3-yaml python3-dev python3-venv pybind11-dev
)
for arg in "$@"; do
  case "$arg" in
    --robustness) packages+=(clang-14 libclang-rt-14-dev) ;;
    --slurm) packages+=(slurm-wlm munge) ;;
    *) echo "install-deps.sh: unknown argument '$arg' (expected --robustness or --slurm)" >&2; exit 2 ;;
  esac
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${packages[@]}"
