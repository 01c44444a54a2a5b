#!/usr/bin/env bash
# CI step for issue 8 (robustness), run after the normal build and tests:
#   1. the test suite built with AddressSanitizer + UndefinedBehaviorSanitizer (gcc, -O1) and
#      run under ctest - any sanitizer report fails it;
#   2. each libFuzzer target (clang) for PRENAV_FUZZ_SECONDS (default 60) from its committed
#      seed corpus - any crash, sanitizer report, timeout or out-of-memory fails it.
# Needs clang and libclang-rt-14-dev (libFuzzer) besides scripts/install-deps.sh's packages.
set -euo pipefail
cd "$(dirname "$0")/.."
echo "+ scripts/run-sanitizers.sh build-asan"
scripts/run-sanitizers.sh build-asan
echo "+ scripts/run-fuzzers.sh ${PRENAV_FUZZ_SECONDS:-60} build-fuzz"
scripts/run-fuzzers.sh "${PRENAV_FUZZ_SECONDS:-60}" build-fuzz
