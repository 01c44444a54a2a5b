#!/usr/bin/env bash
# Installs every build, test and plotting dependency of prenav from Debian 12 packages.
# Idempotent; must run as root (or through sudo). Nothing is downloaded outside apt.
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
  libspdlog-dev libfmt-dev
  nlohmann-json3-dev
  python3 python3-numpy python3-matplotlib
)

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi

export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${packages[@]}"
