#!/usr/bin/env bash
# The check on a real GPU, for a session that is lent a GPU machine (the `device` tool), which
# starts bare (no Debian packages, nothing reachable) and counts every minute.
#   tools/gpu_check.sh pack   here: a Release build of the tests and the bench (no peers), with
#                             every shared library they load that a bare Linux lacks (Ceres,
#                             Embree, the Vulkan loader, the validation layer, ...), packed into
#                             .gpu_pack/vkslam-gpu.tar.xz (ignored by git; about 35 MiB)
#   tools/gpu_check.sh run    there, from the repository root, with `.gpu_pack` carried: unpacks,
#                             finds the NVIDIA driver, then runs the Vulkan tests (validation
#                             layer on, any message fails) and the bench on both backends, and
#                             writes gpu_tests.log, gpu_bench.txt / .json and
#                             gpu_bench_tree.txt (the registrations with --device-nearest tree)
#                             under $OUT (or ./gpu_check_out without one)
# A device call: run(command="bash tools/gpu_check.sh run", carry=[".gpu_pack"], timeout_s=480).
# `run` works here too (on lavapipe), which is how the pack is checked before any device time.
set -euo pipefail
cd "$(dirname "$0")/.."
pack_dir=.gpu_pack
archive=$pack_dir/vkslam-gpu.tar.xz

pack() {
  source tools/install_deps.sh
  vkslam_install_deps --test  # GoogleTest and the validation layer are test packages
  local build=build/gpu-pack
  cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=Release -DVKSLAM_BUILD_BENCH=ON \
    -DVKSLAM_BENCH_PEERS=OFF -DVKSLAM_BUILD_TOOLS=OFF -DVKSLAM_BUILD_TESTS=ON
  cmake --build "$build" -j"$(nproc)" --target vkslam_tests vkslam_bench
  local stage
  stage=$(mktemp -d)
  mkdir -p "$stage/bin" "$stage/lib" "$stage/layers"
  cp "$build/tests/vkslam_tests" "$build/bench/vkslam-bench" "$stage/bin/"
  strip "$stage/bin/"*
  local layer=/usr/lib/x86_64-linux-gnu/libVkLayer_khronos_validation.so
  cp "$layer" "$stage/lib/"
  cp /usr/share/vulkan/explicit_layer.d/VkLayer_khronos_validation.json "$stage/layers/"
  cp -L /usr/lib/x86_64-linux-gnu/libvulkan.so.1 "$stage/lib/"
  # Every library the binaries and the layer load, except the C library itself (the target
  # has its own, newer one; ours would not match its loader).
  ldd "$stage/bin/"* "$layer" | awk '/=> \//{print $3}' | sort -u |
    grep -Ev '/(libc|libm|libdl|libpthread|librt|ld-linux[^/]*)\.so' |
    while read -r lib; do cp -L "$lib" "$stage/lib/"; done
  mkdir -p "$pack_dir"
  tar -C "$stage" -cJf "$archive" bin lib layers
  rm -rf "$stage"
  echo "packed $(du -h "$archive" | cut -f1) into $archive: carry '$pack_dir' to the device"
}

run() {
  [ -f "$archive" ] || { echo "no $archive: run 'tools/gpu_check.sh pack' here first" >&2; exit 1; }
  local out=${OUT:-$PWD/gpu_check_out}
  mkdir -p "$out"
  local root=/tmp/vkslam-gpu
  rm -rf "$root" && mkdir -p "$root"
  tar -C "$root" -xJf "$archive" 2>/dev/null ||  # without xz, Python's lzma reads it too
    python3 -c 'import sys, tarfile; tarfile.open(sys.argv[1]).extractall(sys.argv[2])' \
      "$archive" "$root"
  # The GCC runtime is backward compatible: where the machine has its own (newer) copy, ours
  # must not shadow it for the driver's libraries loaded into the same process.
  local lib
  for lib in libstdc++.so.6 libgcc_s.so.1 libgomp.so.1 libquadmath.so.0 libgfortran.so.5; do
    if ldconfig -p 2>/dev/null | grep -q "$lib "; then rm -f "$root/lib/$lib"; fi
  done
  # The binaries name the fixtures by the path of the checkout they were built in.
  if [ ! -e /work/main/tests/data ] && [ "$PWD" != /work/main ]; then
    mkdir -p /work && ln -sfn "$PWD" /work/main
  fi
  export LD_LIBRARY_PATH=$root/lib${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}
  for lib in /usr/local/nvidia/lib64 /usr/local/nvidia/lib; do  # the driver's own libraries
    if [ -d "$lib" ]; then LD_LIBRARY_PATH=$LD_LIBRARY_PATH:$lib; fi
  done
  export VK_LAYER_PATH=$root/layers
  local nvidia=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
  if ! ls /usr/share/vulkan/icd.d/nvidia* /etc/vulkan/icd.d/nvidia* >/dev/null 2>&1 &&
     [ -f "$nvidia" ]; then
    export VK_DRIVER_FILES=$nvidia VK_ICD_FILENAMES=$nvidia
  fi
  export MESA_SHADER_CACHE_DISABLE=true
  nvidia-smi --query-gpu=name,driver_version --format=csv,noheader 2>/dev/null || true
  echo "== Vulkan tests (VKSLAM_BACKEND=vulkan, validation layer on)"
  local status=0
  (cd /work/main && VKSLAM_BACKEND=vulkan "$root/bin/vkslam_tests" --gtest_brief=1 \
    --gtest_filter='*Vulkan*:*Parity*:EngineTest*:BackendChoice*:*DeviceNearest*') \
    > "$out/gpu_tests.log" 2>&1 || status=$?
  tail -n 25 "$out/gpu_tests.log"
  echo "== bench, both backends (no peers in this build, no odometry: its data is not carried)"
  (cd /work/main && "$root/bin/vkslam-bench" --backends cpu,vulkan --no-odometry --runs 5 \
    --json "$out/gpu_bench.json") > "$out/gpu_bench.txt" 2>&1 || status=$?
  cat "$out/gpu_bench.txt"
  echo "== registrations again, the search on the host-built tree (a GPU walks the grid by default)"
  (cd /work/main && "$root/bin/vkslam-bench" --backends vulkan --no-planes --no-odometry \
    --device-nearest tree --runs 5) > "$out/gpu_bench_tree.txt" 2>&1 || status=$?
  grep -A 40 '^pair ' "$out/gpu_bench_tree.txt" || cat "$out/gpu_bench_tree.txt"
  return "$status"
}

case "${1:-}" in
  pack) pack ;;
  run) run ;;
  *) echo "usage: tools/gpu_check.sh pack|run" >&2; exit 2 ;;
esac
