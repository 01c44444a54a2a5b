#!/usr/bin/env bash
# Build the test suite, the apps it runs and the libFuzzer targets with AddressSanitizer +
# UndefinedBehaviorSanitizer (clang, -O1) and run the suite under ctest. Any sanitizer report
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
cmake --build "$build_dir" -j"$jobs"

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
# Not run here (all run in the normal build):
# - the consumer test builds an outside project against the installed (sanitized) library with
#   the consumer's own flags; it checks packaging, not memory safety;
# - the statistical ensembles (the sigma-point and R-calibration normalised errors, the
#   sigma-point accuracy ensemble, the independent-frames consistency run) and the image parity
#   run: each repeats, tens of times, frames whose every code path a single-frame test of the
#   same file runs here once; together they are 37% of the suite's test time (87 of 236 s in
#   the normal build's ctest cost data, 2026-12-20) and CI has 30 minutes on 2 cores.
skip='^consumer_find_package$'
skip+='|^update_sigma_point_search_test[.]SigmaPointSearch[.](TrackingErrorIsTheGaussNewtonSearchsOnTheSameFrames|NormalisedErrorsHaveUnitVarianceOnAverage)$'
skip+='|^update_r_calibration_test[.]RCalibration[.].*NormalisedErrorsHaveUnitVarianceOnAverage$'
skip+='|^sim_image_consistency_test[.]ImageConsistency[.]PrecontactOnFramesThePredictionDidNotDraw$'
skip+='|^sim_parity_test[.]SimParity[.]ImageRunIsTheSameBitForBitAloneTwiceAndInAnEnsemble$'
# - the two display app runs (a dataset replayed with and without --overlay/--mcap, 12-20 s
#   each in the normal build): the overlay writer and the MCAP bundle they drive run here in
#   test/viz/overlay_test.cpp, and the replay itself in the replay app tests.
skip+='|^apps_viz_app_test[.]VizApp[.](OverlayWritesOneVideoFramePerImageAndChangesNoEstimate|McapHoldsEveryChannelWithItsSchemaAndCount)$'
ctest --test-dir "$build_dir" --output-on-failure -j"$jobs" -E "$skip"
