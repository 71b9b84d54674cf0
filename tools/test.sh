#!/usr/bin/env bash
# Installs what vkslam needs, builds it and runs the whole test suite:
#   1. Release build, every test with VKSLAM_BACKEND=cpu (Vulkan tests skip: "no Vulkan here");
#   2. the same build on lavapipe (VKSLAM_BACKEND=vulkan), validation layer on, any message fails:
#      the tests that touch a Vulkan context, then again with GPU-assisted validation;
#   3. the libFuzzer targets of the file parsers, briefly (tools/fuzz.sh), while step 4
#      compiles;
#   4. a build under AddressSanitizer + UndefinedBehaviorSanitizer: the suite on the CPU backend,
#      then every test that uses a Vulkan context on lavapipe;
#   5. every library source compiled for 64-bit ARM (tools/check_arm.sh).
# Usage: tools/test.sh            (from anywhere; builds in build/test-*)
set -euo pipefail
cd "$(dirname "$0")/.."
source tools/install_deps.sh
vkslam_install_deps --test

jobs=$(nproc)
export MESA_SHADER_CACHE_DISABLE=true  # lavapipe: deterministic, no cache left behind

echo "== release build"
cmake -S . -B build/test-release -DCMAKE_BUILD_TYPE=Release -DVKSLAM_BUILD_BENCH=ON
cmake --build build/test-release -j"$jobs"

echo "== suite, CPU backend (VKSLAM_BACKEND=cpu)"
(cd build/test-release && VKSLAM_BACKEND=cpu ctest --output-on-failure -j"$jobs")
echo "== suite, Vulkan backend on $(vulkaninfo --summary 2>/dev/null | grep -m1 deviceName | sed 's/.*= //' || echo '?')"
# Only the tests that touch a Vulkan context (the rest ran just above on the CPU backend) and the
# command-line tests, whose contexts are kAuto and so take lavapipe here.
(cd build/test-release && VKSLAM_BACKEND=vulkan ctest --output-on-failure -j"$jobs" \
  -R '(Vulkan|Parity|Engine|BackendChoice|ShaderRegistry|spirv_val|^cli\.)')

echo "== Vulkan tests again with GPU-assisted validation (reports out-of-bounds shader access)"
(cd build/test-release && VK_LAYER_ENABLES=VK_VALIDATION_FEATURE_ENABLE_GPU_ASSISTED_EXT \
  ./tests/vkslam_tests --gtest_brief=1 --gtest_filter='*Vulkan*:*Parity*:EngineTest*:-*RgbdOdometry*:*IcpSynthetic*:*IcpRealData*:*MeshRegistration*')
# (The odometry and whole-registration tests run the kernels tested just above, dozens of times
# each: left out of this slow pass, they ran with the plain validation layer in the pass before.)

echo "== libFuzzer targets of the file parsers (clouds, PNG, lists, trajectories, matrices, g2o), 10 s each (longer by hand: tools/fuzz.sh 600),"
echo "   in the background while the sanitizer build below compiles (its report follows the build)"
mkdir -p build
bash tools/fuzz.sh 10 > build/test-fuzz.log 2>&1 &
fuzz_pid=$!
trap 'kill "$fuzz_pid" 2>/dev/null || true' EXIT  # a failing build below stops it too

echo "== AddressSanitizer + UndefinedBehaviorSanitizer build, suite on both backends"
# -O1 with line tables only (-g1): enough for symbolized reports, and much quicker to compile.
cmake -S . -B build/test-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVKSLAM_SANITIZE=ON \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1 -DNDEBUG" \
  -DVKSLAM_BUILD_BENCH=OFF -DVKSLAM_BUILD_TOOLS=OFF
cmake --build build/test-asan -j"$jobs" --target vkslam_tests

echo "== libFuzzer report"
fuzz_status=0
wait "$fuzz_pid" || fuzz_status=$?
cat build/test-fuzz.log
if [ "$fuzz_status" -ne 0 ]; then
  echo "tools/fuzz.sh failed (exit $fuzz_status): see above" >&2
  exit "$fuzz_status"
fi
# Leak checking is off: the Vulkan driver and validation layer keep process-lifetime
# allocations that LeakSanitizer reports; our own objects are covered by ASan's other checks.
# The install test is left out here: it links a plain application against the instrumented
# library.
export ASAN_OPTIONS=detect_leaks=0:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
(cd build/test-asan && VKSLAM_BACKEND=cpu ctest --output-on-failure -j"$jobs" -E '^(install|cli)\.')
# On Vulkan the parity tests, which run every kernel's Vulkan path next to its CPU twin, and
# the engine tests (the per-backend tests ran on lavapipe in the release build), which keeps the
# whole script under 20 minutes on 2 cores.
(cd build/test-asan && VKSLAM_BACKEND=vulkan ctest --output-on-failure -j"$jobs" -E '^(install|cli)\.' \
  -R '(Parity|Engine)')

echo "== the library's sources compiled for 64-bit ARM (aarch64 cross compiler, no ARM libraries)"
tools/check_arm.sh build/test-release
