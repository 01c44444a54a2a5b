#!/usr/bin/env bash
# Build the library's unit tests and the libFuzzer targets with AddressSanitizer +
# UndefinedBehaviorSanitizer (clang, -O1) and run those tests under ctest. Any sanitizer report
# fails the test that produced it (-fno-sanitize-recover=all, halt_on_error=1). Benchmarks
# are not built. One clang build serves both this script and scripts/run-fuzzers.sh
# (PRENAV_FUZZ=ON instruments the library for libFuzzer as well; the tests link it without
# libFuzzer's main). Clang, not gcc: gcc's -fsanitize=undefined doubles the compile time of
# the Eigen-heavy sources and its shared libubsan reports its own start-up allocations as
# leaks.
#
#   scripts/run-sanitizers.sh [BUILD_DIR]      (default: build-san)
#
# LeakSanitizer suppressions (scripts/lsan.supp) are scoped to Mesa/EGL/LLVM libraries only;
# a leak whose stack has no frame in them - any leak in prenav code - is still reported.
set -euo pipefail
cd "$(dirname "$0")/.."
src_dir=$(pwd)
build_dir=${1:-build-san}
jobs=${PRENAV_JOBS:-2}

cmake -S . -B "$build_dir" -G Ninja \
  -DCMAKE_C_COMPILER="${CC_SAN:-clang-14}" -DCMAKE_CXX_COMPILER="${CXX_SAN:-clang++-14}" \
  -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g1" -DCMAKE_C_FLAGS_RELWITHDEBINFO="-O1 -g1" \
  -DPRENAV_FUZZ=ON -DPRENAV_BUILD_BENCHMARKS=OFF -DPRENAV_WERROR=OFF
# What runs under the sanitizers: the library's unit tests, stage by stage (the test files of
# test/<stage>/, stages below), and the fuzz targets. Not built here (all run in the normal
# build, and CI has 30 minutes on 2 cores):
# - test/apps and test/sim: they drive the apps and the simulator, thin layers over the same
#   library code the unit tests run here, as processes and ensembles (minutes under ASan);
# - filter_monte_carlo_test: 200-run Monte Carlo ensembles of the filter's pure Eigen algebra
#   (a quarter of the normal suite's test time), whose every code path the filter's own unit
#   tests run here once.
stages=(geo io ins dynamics filter render vision update nav eval replay viz)
targets=(prenav_shaders)
for stage in "${stages[@]}"; do
  for src in test/"$stage"/*_test.cpp; do
    name=${stage}_$(basename "$src" .cpp)
    [ "$name" = filter_monte_carlo_test ] && continue
    targets+=("$name")
  done
done
for src in test/fuzz/*_fuzz.cpp; do
  targets+=("fuzz_$(basename "$src" _fuzz.cpp)")
done
cmake --build "$build_dir" -j"$jobs" --target "${targets[@]}"

export ASAN_OPTIONS="halt_on_error=1:abort_on_error=0:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1:check_initialization_order=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
export LSAN_OPTIONS="suppressions=${src_dir}/scripts/lsan.supp:print_suppressions=0"
# Mesa unloads its driver (swrast_dri.so, and with it libLLVM) at eglTerminate, so the stacks
# of the allocations it keeps for the process's lifetime end in an "<unknown module>" that no
# suppression can name. Preloaded, the driver stays mapped and its frames are attributed (and
# suppressed by scripts/lsan.supp); nothing else changes.
for dri in /usr/lib/*/dri/swrast_dri.so; do
  if [ -f "$dri" ]; then export LD_PRELOAD="$dri"; fi
done
# Of the unit tests built, not run here (they run in the normal build): the statistical
# ensembles (the sigma-point and R-calibration normalised errors, the sigma-point accuracy
# ensemble). Each repeats, tens of times, frames whose every code path a single-frame test of
# the same file runs here once. The consumer test (packaging, not memory safety), the Python
# tests and the second truth generator are not among the targets.
skip='^update_sigma_point_search_test[.]SigmaPointSearch[.](TrackingErrorIsTheGaussNewtonSearchsOnTheSameFrames|NormalisedErrorsHaveUnitVarianceOnAverage)$'
skip+='|^update_r_calibration_test[.]RCalibration[.].*NormalisedErrorsHaveUnitVarianceOnAverage$'
only="^($(IFS='|'; echo "${targets[*]}"))[.]"
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" -R "$only" -E "$skip"
