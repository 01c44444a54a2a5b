#!/usr/bin/env bash
# CI step for issue 8 (robustness), run by .ci/run after README's two quick-start lines:
#   1. clang and libFuzzer (scripts/install-deps.sh --robustness; root, or sudo);
#   2. the test suite built with AddressSanitizer + UndefinedBehaviorSanitizer (clang, -O1)
#      and run under ctest - any sanitizer report fails it (scripts/run-sanitizers.sh);
#   3. each libFuzzer target for PRENAV_FUZZ_SECONDS (default 60) from its committed seed
#      corpus, from the same build - any crash, sanitizer report, timeout or out-of-memory
#      fails it (scripts/run-fuzzers.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
echo "+ scripts/install-deps.sh --robustness"
scripts/install-deps.sh --robustness
echo "+ scripts/run-sanitizers.sh build-san"
scripts/run-sanitizers.sh build-san
echo "+ scripts/run-fuzzers.sh ${PRENAV_FUZZ_SECONDS:-60} build-san"
scripts/run-fuzzers.sh "${PRENAV_FUZZ_SECONDS:-60}" build-san
