#!/usr/bin/env bash
# Run each libFuzzer target (clang, ASan + UBSan) for a bounded time.
#
#   scripts/run-fuzzers.sh [SECONDS_PER_TARGET] [BUILD_DIR]     (defaults: 60, build-san)
#
# BUILD_DIR is configured with PRENAV_FUZZ=ON (scripts/run-sanitizers.sh makes it) unless it
# already is; only the fuzz targets are built here. Each target starts from its committed
# seed corpus test/fuzz/corpus/<name>/ (read only; new inputs go to BUILD_DIR/fuzz-corpus/
# <name>/) and stops after SECONDS. A crash, a sanitizer report, a timeout (> 10 s on one
# input) or an out-of-memory (> 2 GB) fails the script; the reproducer is left in
# BUILD_DIR/fuzz-artifacts/. Reproduce with BUILD_DIR/test/fuzz/fuzz_<name> <file>. The
# executions of each run are printed at the end.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-60}
build_dir=${2:-build-san}
jobs=${PRENAV_JOBS:-2}

if ! grep -qs '^PRENAV_FUZZ:BOOL=ON' "$build_dir/CMakeCache.txt"; then
  cmake -S . -B "$build_dir" -G Ninja \
    -DCMAKE_C_COMPILER="${CC_SAN:-clang-14}" -DCMAKE_CXX_COMPILER="${CXX_SAN:-clang++-14}" \
    -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
    -DPRENAV_FUZZ=ON -DPRENAV_BUILD_TESTS=OFF -DPRENAV_BUILD_APPS=OFF \
    -DPRENAV_BUILD_BENCHMARKS=OFF -DPRENAV_WERROR=OFF
fi
targets=()
for src in test/fuzz/*_fuzz.cpp; do
  targets+=("$(basename "$src" _fuzz.cpp)")
done
cmake --build "$build_dir" -j"$jobs" --target "${targets[@]/#/fuzz_}"

export ASAN_OPTIONS="halt_on_error=1:detect_leaks=1:allocator_may_return_null=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
mkdir -p "$build_dir/fuzz-artifacts" "$build_dir/fuzz-logs"
status=0
for name in "${targets[@]}"; do
  work="$build_dir/fuzz-corpus/$name"
  mkdir -p "$work"
  log="$build_dir/fuzz-logs/$name.log"
  echo "+ fuzz_$name for ${seconds} s"
  if ! "$build_dir/test/fuzz/fuzz_$name" -max_total_time="$seconds" -timeout=10 \
      -rss_limit_mb=2048 -max_len=16384 -print_final_stats=1 \
      -artifact_prefix="$build_dir/fuzz-artifacts/${name}-" \
      "$work" "test/fuzz/corpus/$name" >"$log" 2>&1; then
    echo "fuzz_$name FAILED; the tail of $log:" >&2
    tail -n 60 "$log" >&2
    status=1
  fi
  grep -E "^(Done|stat::number_of_executed_units|stat::peak_rss_mb)" "$log" || true
done
exit $status
