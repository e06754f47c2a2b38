#!/usr/bin/env bash
# Installs the Debian 12 packages selmlt builds, tests and benchmarks with (as root, or
# with sudo when it is there).
set -euo pipefail
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends \
  build-essential cmake pkg-config \
  pocl-opencl-icd ocl-icd-opencl-dev opencl-headers opencl-clhpp-headers clinfo \
  libopenimageio-dev openimageio-tools libopenexr-dev \
  libtinygltf-dev nlohmann-json3-dev libstb-dev \
  libembree-dev libcli11-dev libgtest-dev libbenchmark-dev \
  clang libclang-rt-14-dev \
  libopenmpi-dev openmpi-bin \
  python3 python3-numpy python3-matplotlib >/dev/null
