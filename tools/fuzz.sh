#!/usr/bin/env bash
# Fuzzes the point-cloud readers (host/io/point_cloud_io.h) with libFuzzer + ASan + UBSan.
#   tools/fuzz.sh [seconds per target, default 10]
# Builds tests/fuzz in build/fuzz with clang (installing clang-14 and libclang-rt-14-dev when
# clang++ or its fuzzer runtime is missing), runs fuzz_ply, fuzz_pcd, fuzz_kitti and fuzz_xyz in
# turn on a fresh copy of their seed corpus (tests/fuzz/corpus/<target>; the source tree is
# never written), prints one line per target with the executions done, and exits non-zero when
# any target crashed, leaked, hung (> 10 s on one input) or ran out of memory (> 1024 MB); the
# input that did it is left in build/fuzz/artifacts/<target>/.
set -euo pipefail
cd "$(dirname "$0")/.."

seconds="${1:-10}"
if ! [[ "$seconds" =~ ^[0-9]+$ ]] || [ "$seconds" -lt 1 ]; then
  echo "usage: tools/fuzz.sh [seconds per target >= 1]" >&2
  exit 2
fi

fuzzer_works() {
  command -v clang++ >/dev/null 2>&1 || return 1
  local probe
  probe="$(mktemp -d)"
  printf 'extern "C" int LLVMFuzzerTestOneInput(const unsigned char*, unsigned long) '`
        `'{ return 0; }\n' > "$probe/probe.cpp"
  clang++ -fsanitize=fuzzer "$probe/probe.cpp" -o "$probe/probe" >/dev/null 2>&1
  local status=$?
  rm -rf "$probe"
  return $status
}

if ! fuzzer_works; then
  if [ "$(id -u)" -ne 0 ]; then
    echo "clang++ with libFuzzer is missing: as root, apt-get install clang-14" \
      "libclang-rt-14-dev" >&2
    exit 1
  fi
  echo "== installing clang-14 and libclang-rt-14-dev"
  apt-get update
  DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends clang-14 \
    libclang-rt-14-dev
  if ! command -v clang++ >/dev/null 2>&1; then
    ln -sf /usr/bin/clang-14 /usr/local/bin/clang
    ln -sf /usr/bin/clang++-14 /usr/local/bin/clang++
  fi
  fuzzer_works || { echo "clang++ -fsanitize=fuzzer still fails" >&2; exit 1; }
fi

build=build/fuzz
echo "== building the fuzz targets in $build"
CC=clang CXX=clang++ cmake -S tests/fuzz -B "$build" >/dev/null
cmake --build "$build" -j2

export ASAN_OPTIONS="${ASAN_OPTIONS:-detect_leaks=1}"
export UBSAN_OPTIONS="${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}"
failed=0
summary=()
for target in ply pcd kitti xyz; do
  corpus="$build/corpus/$target"
  artifacts="$build/artifacts/$target/"
  log="$build/fuzz_$target.log"
  rm -rf "$corpus" && mkdir -p "$corpus" "$artifacts"
  cp tests/fuzz/corpus/"$target"/* "$corpus"/
  echo "== fuzz_$target for $seconds s"
  status=0
  "$build/fuzz_$target" -max_total_time="$seconds" -max_len=65536 -rss_limit_mb=1024 \
    -timeout=10 -print_final_stats=1 -artifact_prefix="$artifacts" "$corpus" >"$log" 2>&1 ||
    status=$?
  runs="$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)"
  units="$(ls "$corpus" | wc -l)"
  if [ "$status" -eq 0 ]; then
    line="fuzz_$target: ok, ${runs:-?} executions in $seconds s, corpus $units inputs"
  else
    failed=1
    line="fuzz_$target: FAILED (exit $status) after ${runs:-?} executions; log $log,"
    line+=" input in $artifacts"
    grep -m 5 -E "ERROR|SUMMARY|runtime error|deadly signal|timeout|out-of-memory" "$log" >&2 ||
      true
  fi
  echo "$line"
  summary+=("$line")
done
echo "== summary"
printf '%s\n' "${summary[@]}"
exit "$failed"
