#!/usr/bin/env bash
# A mutation check you can rerun (issue 16): applies each deliberate bug of
# scripts/mutations.txt to the source tree, one at a time, rebuilds, runs the fast suite (every
# ctest test but the long ensembles and external builds named in SLOW below) and reports
# whether some test failed (killed) or none did (survived). Each file is restored from a copy
# afterwards, also when the script is interrupted.
#
#   scripts/mutation-check.sh [BUILD_DIR] [MUTATION_ID...]     (default: build, every mutation)
#
# Writes BUILD_DIR/mutation-report.md. About 1.5-3 minutes per mutation on the 2-core VM (an
# incremental build of what includes the file, then the fast suite); not run in CI.
set -uo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build}"
shift || true
only=("$@")
SLOW='monte_carlo_test|faults_test|ImageRunIsTheSame|python_bindings|consumer_find_package|slurm'
report="$build/mutation-report.md"
tmp="$(mktemp -d)"
current=""
restore() { [ -n "$current" ] && cp "$tmp/original" "$root/$current" && current=""; }
trap 'restore; rm -rf "$tmp"' EXIT INT TERM

echo "| mutation | what it breaks | result | first failing tests |" > "$report"
echo "|---|---|---|---|" >> "$report"
survivors=0
while IFS='|' read -r id file from to what; do
  id="$(echo "$id" | xargs)"
  [ -z "$id" ] || [ "${id:0:1}" = "#" ] && continue
  if [ ${#only[@]} -gt 0 ] && [[ ! " ${only[*]} " =~ " $id " ]]; then continue; fi
  file="$(echo "$file" | xargs)"
  from="$(echo "$from" | sed 's/^ *//; s/ *$//')"
  to="$(echo "$to" | sed 's/^ *//; s/ *$//')"
  what="$(echo "$what" | sed 's/^ *//; s/ *$//')"
  cp "$root/$file" "$tmp/original"
  current="$file"
  if ! FROM="$from" TO="$to" /usr/bin/python3 - "$root/$file" << 'PY'
import os, sys
p = sys.argv[1]
s = open(p).read()
n = s.count(os.environ["FROM"])
if n != 1:
    sys.exit(f"mutation text found {n} times in {p}")
open(p, "w").write(s.replace(os.environ["FROM"], os.environ["TO"]))
PY
  then
    echo "| $id | $what | not applied (text not found once) | |" >> "$report"
    restore
    continue
  fi
  start=$(date +%s)
  if ! cmake --build "$build" -j2 > "$tmp/build.log" 2>&1; then
    result="killed (does not build)"
    failing=""
  else
    ctest --test-dir "$build" -j2 -E "$SLOW" > "$tmp/test.log" 2>&1
    failing="$(grep -E '^\s+[0-9]+ - ' "$tmp/test.log" | grep -v -E 'Skipped|Disabled' | sed 's/^ *[0-9]* - //; s/ (.*//' | head -3 | paste -sd ',' -)"
    if [ -n "$failing" ]; then result="killed"; else result="**survived**"; survivors=$((survivors + 1)); fi
  fi
  echo "| $id | $what | $result ($(($(date +%s) - start)) s) | $failing |" >> "$report"
  echo "$id: $result"
  restore
done < "$root/scripts/mutations.txt"
# Rebuild the unmutated tree.
cmake --build "$build" -j2 > /dev/null 2>&1
cat "$report"
echo "survivors: $survivors (report: $report)"
exit $((survivors > 0))
