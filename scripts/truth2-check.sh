#!/usr/bin/env bash
# The consistency check on a second truth generator (README "A second truth generator"):
# for RUNS seeds (201, 202, ...: none of them a calibration seed, 101-102 or 1001) and each
# scenario, prenav_sim records run 0 of that seed as a dataset (prenav's own truth frames),
# scripts/truth2-render.py re-renders its frames with the second generator, and
# prenav_replay runs the navigator over both; scripts/truth2_table.py prints one table of
# NEES/NIS means against the 95% bounds of the ensemble mean, RMS from 10 s and the
# accepted fraction, for both generators side by side. Not in CI: about 1.5 min per run and
# scenario on the 2-core VM.
#   scripts/truth2-check.sh [RUNS] [WORK_DIR] [SCENARIO.yaml ...]
#     RUNS      seeds per scenario (default 10)
#     WORK_DIR  default truth2_out/ (kept: a second call reuses what is complete)
#     SCENARIO  default config/scenarios/precontact_nav_realistic.yaml and contact_nav_realistic.yaml
# Needs build/apps/prenav_sim and prenav_replay (BUILD_DIR, default build) and the venv of
# scripts/truth2-venv.sh (TRUTH2_VENV, default .venv-truth2). JOBS (default 2) seeds at once.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
runs="${1:-10}"
work="${2:-$root/truth2_out}"
shift $(( $# < 2 ? $# : 2 ))
scenarios=("$@")
if [[ ${#scenarios[@]} -eq 0 ]]; then
  scenarios=("$root/config/scenarios/precontact_nav_realistic.yaml"
             "$root/config/scenarios/contact_nav_realistic.yaml")
fi
build="${BUILD_DIR:-$root/build}"
venv="${TRUTH2_VENV:-$root/.venv-truth2}"
jobs="${JOBS:-2}"
if ! [[ "$runs" =~ ^[1-9][0-9]*$ ]]; then
  echo "truth2-check: RUNS: must be a positive integer, got '$runs'" >&2; exit 2
fi
for exe in prenav_sim prenav_replay; do
  [[ -x "$build/apps/$exe" ]] || { echo "truth2-check: $build/apps/$exe: not built" >&2; exit 2; }
done
[[ -x "$venv/bin/python" ]] || { echo "truth2-check: $venv: no venv (run scripts/truth2-venv.sh)" >&2; exit 2; }
for s in "${scenarios[@]}"; do
  [[ -f "$s" ]] || { echo "truth2-check: $s: no such scenario" >&2; exit 2; }
done

one() {  # scenario seed
  local scen="$1" seed="$2" name dir
  name="$(basename "$scen" .yaml)"
  dir="$work/$name/$seed"
  mkdir -p "$dir"
  if [[ ! -d "$dir/ds" ]]; then
    rm -rf "$dir/ds.partial" "$dir/sim"
    "$build/apps/prenav_sim" "$scen" --runs 1 --seed "$seed" --threads 1 --no-plots \
      --write-dataset "$dir/ds.partial" --out "$dir/sim" > "$dir/sim.log" 2>&1
    mv "$dir/ds.partial" "$dir/ds"
  fi
  if [[ ! -d "$dir/ds_truth2" ]]; then
    "$venv/bin/python" "$root/scripts/truth2-render.py" "$dir/ds" "$dir/ds_truth2" \
      --seed "$seed" > "$dir/render.log" 2>&1
  fi
  for gen in own truth2; do
    local ds="$dir/ds"
    [[ "$gen" == truth2 ]] && ds="$dir/ds_truth2"
    if [[ ! -f "$dir/$gen/summary.json" ]]; then
      "$build/apps/prenav_replay" "$ds" --config "$scen" --out "$dir/$gen" --no-plots \
        > "$dir/$gen.log" 2>&1
    fi
  done
  echo "truth2-check: $name seed $seed done"
}

start=$SECONDS
for scen in "${scenarios[@]}"; do
  for ((k = 0; k < runs; ++k)); do
    one "$scen" $((201 + k)) &
    while (( $(jobs -rp | wc -l) >= jobs )); do wait -n || true; done
  done
done
wait
status=0
for scen in "${scenarios[@]}"; do
  for ((k = 0; k < runs; ++k)); do
    d="$work/$(basename "$scen" .yaml)/$((201 + k))"
    if [[ ! -f "$d/own/summary.json" || ! -f "$d/truth2/summary.json" ]]; then
      echo "truth2-check: $d: incomplete (see its logs)" >&2
      status=1
    fi
  done
done
echo "truth2-check: $((SECONDS - start)) s"
"$venv/bin/python" "$root/scripts/truth2_table.py" "$work"
exit $status
