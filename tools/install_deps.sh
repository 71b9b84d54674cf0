#!/usr/bin/env bash
# Installs the Debian 12 packages vkslam needs (as root, or through sudo). Sourced by
# tools/test.sh and tools/demo.sh; `tools/install_deps.sh --peers` also installs the benchmark
# peers (PCL, Open3D), `--test` what only the test suite uses (GoogleTest, spirv-val, the
# Vulkan validation layer, clang for libFuzzer, the aarch64 cross compiler). Does nothing when
# everything is already installed.
set -euo pipefail

VKSLAM_PACKAGES=(
  build-essential cmake pkg-config
  mesa-vulkan-drivers libvulkan-dev glslang-tools
  libglm-dev libeigen3-dev libembree-dev libceres-dev
  libcli11-dev nlohmann-json3-dev libpng-dev liblzf-dev
)
VKSLAM_PEER_PACKAGES=(libpcl-dev libopen3d-dev)
# Only the test suite's (tools/test.sh) extra checks use these.
VKSLAM_TEST_PACKAGES=(
  libgtest-dev libgmock-dev  # the GoogleTest suite
  spirv-tools vulkan-validationlayers vulkan-tools  # spirv-val, the validation layer, vulkaninfo
  clang libclang-rt-14-dev  # libFuzzer targets of the file readers (tools/fuzz.sh)
  g++-aarch64-linux-gnu     # the ARM compile check (tools/check_arm.sh)
)

vkslam_install_deps() {
  local wanted=("${VKSLAM_PACKAGES[@]}")
  if [[ "${1:-}" == "--peers" ]]; then wanted+=("${VKSLAM_PEER_PACKAGES[@]}"); fi
  if [[ "${1:-}" == "--test" ]]; then wanted+=("${VKSLAM_TEST_PACKAGES[@]}"); fi
  local missing=()
  for p in "${wanted[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [[ ${#missing[@]} -eq 0 ]]; then
    echo "vkslam: all ${#wanted[@]} Debian packages already installed"
    return 0
  fi
  local sudo=""
  if [[ $(id -u) -ne 0 ]]; then
    command -v sudo >/dev/null || { echo "vkslam: need root (or sudo) to install: ${missing[*]}" >&2; return 1; }
    sudo="sudo"
  fi
  echo "vkslam: installing ${missing[*]}"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
  vkslam_install_deps "$@"
fi
