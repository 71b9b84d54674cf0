#!/usr/bin/env bash
# Portability check: compiles every library source (engine, kernels, host) for 64-bit ARM with
# Debian's cross compiler, unoptimised and linked to nothing (no ARM libraries are installed:
# the headers of Eigen, Ceres, Embree and Vulkan come from the host's /usr/include, after the
# cross compiler's own). x86-only code (intrinsics, target_clones) must be guarded, and this catches
# what is not. Usage: tools/check_arm.sh [BUILD_DIR] (a configured build, for its include/ link).
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build/test-release}
cxx=aarch64-linux-gnu-g++
if ! command -v "$cxx" >/dev/null; then
  echo "check_arm: $cxx is missing (Debian: apt-get install g++-aarch64-linux-gnu)" >&2
  exit 1
fi
# (Code generation, not only -fsyntax-only: target attributes are checked there.)
export CHECK_ARM_FLAGS="-std=c++17 -fopenmp -O0 -c -o /dev/null -I$build/include/engine -I$build/include/shaders -I$build/include/kernels \
  -I$build/include/host -I$build/include/shader_id \
  -idirafter /usr/include/eigen3 -idirafter /usr/include"
status=0
find engine kernels host -name '*.cpp' |
  xargs -P "$(nproc)" -n 1 sh -c "$cxx \$CHECK_ARM_FLAGS \"\$0\"" || status=$?
if [ "$status" -ne 0 ]; then
  echo "check_arm: some sources do not compile for aarch64 (above)" >&2
  exit 1
fi
echo "check_arm: $(find engine kernels host -name '*.cpp' | wc -l) sources compile for aarch64"
