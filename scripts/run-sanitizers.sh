#!/usr/bin/env bash
# Build the test suite (and the apps it runs) with AddressSanitizer + UndefinedBehaviorSanitizer
# (gcc, -O1) and run it under ctest. Any sanitizer report fails the test that produced it
# (-fno-sanitize-recover=all, halt_on_error=1). Benchmarks are not built: they add build time
# and no checks. Warnings are not errors here: GCC warns that instrumentation produces false
# -Wmaybe-uninitialized reports (inside Eigen at -O1); the normal build is the -Werror one.
#
#   scripts/run-sanitizers.sh [BUILD_DIR]      (default: build-asan)
#
# LeakSanitizer suppressions (scripts/lsan.supp) are scoped to Mesa/EGL/LLVM libraries only;
# a leak whose stack has no frame in them - any leak in prenav code - is still reported.
set -euo pipefail
cd "$(dirname "$0")/.."
src_dir=$(pwd)
build_dir=${1:-build-asan}
jobs=${PRENAV_JOBS:-2}

cmake -S . -B "$build_dir" -G Ninja \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DPRENAV_SANITIZE=ON -DPRENAV_BUILD_BENCHMARKS=OFF -DPRENAV_WERROR=OFF
cmake --build "$build_dir" -j"$jobs"

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=${src_dir}/scripts/lsan.supp:print_suppressions=0"
# The consumer test builds an outside project against the installed (sanitized) library with
# the consumer's own flags; it checks packaging, not memory safety, and runs in the normal build.
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" -E '^consumer_find_package$'
