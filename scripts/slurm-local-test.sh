#!/usr/bin/env bash
# Proves README's Slurm job array on one machine (issue 14): starts a single-node Slurm
# (Debian's slurm-wlm and munge, on localhost, in a temporary folder), submits README's array
# script - taken from README.md itself, with --array=0-2 for 3 shards - then README's merge as
# a job depending on the array, and checks that the merged summary and run files equal an
# unsharded run of the same scenario number for number (wall_s and latencies aside).
#
#   scripts/slurm-local-test.sh [BUILD_DIR]      (default: build; run as root)
#
# Needs: apt-get install --no-install-recommends slurm-wlm munge (scripts/install-deps.sh
# --slurm). Takes about 3 minutes on a 2-core machine (two 30-run ensembles of precontact_nav);
# ctest runs it under the label "slurm" when configured with -DPRENAV_SLURM_TEST=ON.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="$(cd "${1:-$root/build}" && pwd)"
for tool in slurmctld slurmd sbatch munged; do
  if ! command -v "$tool" > /dev/null; then
    echo "slurm-local-test: $tool missing: apt-get install --no-install-recommends slurm-wlm munge" >&2
    exit 2
  fi
done
if [ "$(id -u)" -ne 0 ]; then
  echo "slurm-local-test: must run as root (it starts munged, slurmctld and slurmd)" >&2
  exit 2
fi

work="$(mktemp -d /tmp/prenav_slurm.XXXXXX)"
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2> /dev/null || true; done
  [ -f "$work/munge/munged.pid" ] && kill "$(cat "$work/munge/munged.pid")" 2> /dev/null || true
  wait 2> /dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT

# ---- munge: its own key and socket, so an installed munge is left alone ------------------
mkdir -p "$work/munge"
chmod 700 "$work/munge"
dd if=/dev/urandom of="$work/munge/munge.key" bs=1024 count=1 status=none
chmod 400 "$work/munge/munge.key"
munged --force --key-file="$work/munge/munge.key" --socket="$work/munge/socket" \
  --pid-file="$work/munge/munged.pid" --log-file="$work/munge/munged.log" \
  --seed-file="$work/munge/seed"
export MUNGE_SOCKET="$work/munge/socket"

# ---- a one-node cluster on localhost ------------------------------------------------------
host="$(hostname -s)"
# Ports of its own (a second copy, or one just stopped, may hold others a while).
port=$((20000 + ($$ % 5000) * 2))
cpus="$(nproc)"
mem_mb="$(awk '/MemTotal/ {print int($2 / 1024 * 0.9)}' /proc/meminfo)"
mkdir -p "$work/state" "$work/spool" "$work/log"
cat > "$work/slurm.conf" << EOF
ClusterName=prenav
SlurmctldHost=$host
SlurmctldPort=$port
SlurmdPort=$((port + 1))
SlurmUser=root
AuthType=auth/munge
AuthInfo=socket=$work/munge/socket
CredType=cred/munge
MpiDefault=none
ProctrackType=proctrack/linuxproc
TaskPlugin=task/none
JobAcctGatherType=jobacct_gather/none
SwitchType=switch/none
SchedulerType=sched/backfill
SelectType=select/cons_tres
SelectTypeParameters=CR_CPU
ReturnToService=2
StateSaveLocation=$work/state
SlurmdSpoolDir=$work/spool
SlurmctldPidFile=$work/slurmctld.pid
SlurmdPidFile=$work/slurmd.pid
SlurmctldLogFile=$work/log/slurmctld.log
SlurmdLogFile=$work/log/slurmd.log
NodeName=$host CPUs=$cpus RealMemory=$mem_mb State=UNKNOWN
PartitionName=local Nodes=$host Default=YES MaxTime=INFINITE State=UP OverSubscribe=YES
EOF
export SLURM_CONF="$work/slurm.conf"
slurmctld -D -f "$SLURM_CONF" > "$work/log/slurmctld.out" 2>&1 &
pids+=($!)
slurmd -D -f "$SLURM_CONF" > "$work/log/slurmd.out" 2>&1 &
pids+=($!)
for _ in $(seq 60); do
  if sinfo -h -o %T 2> /dev/null | grep -qE '^(idle|mixed|allocated)'; then break; fi
  sleep 1
done
if ! sinfo -h -o %T | grep -qE '^(idle|mixed|allocated)'; then
  echo "slurm-local-test: the node did not come up:" >&2
  sinfo >&2 || true
  tail -20 "$work/log/"*.log >&2 || true
  exit 1
fi

# ---- README's job array, verbatim but for the array size ----------------------------------
awk '/As a Slurm job array:/ {want = 1} want && /^```bash$/ {inside = 1; next}
     inside && /^```$/ {exit} inside {print}' "$root/README.md" > "$work/array.sh"
merge_line="$(awk '/^then, after the array/ {want = 1} want && /^```bash$/ {inside = 1; next}
     inside && /^```$/ {exit} inside {print}' "$root/README.md")"
grep -q -- '--shard ${SLURM_ARRAY_TASK_ID}/${SLURM_ARRAY_TASK_COUNT}' "$work/array.sh" || {
  echo "slurm-local-test: README.md has no job array script with --shard" >&2
  exit 1
}
sed -i 's/^#SBATCH --array=.*/#SBATCH --array=0-2/' "$work/array.sh"
printf '#!/bin/bash\n%s\n' "$merge_line" > "$work/merge.sh"
echo "README's array script (3 shards):"
sed 's/^/  /' "$work/array.sh"

cd "$work"
export PATH="$build/apps:$PATH" PRENAV_CONFIG_DIR="$root/config"
# README's paths are relative to the checkout
ln -s "$root/config" "$work/config"
ln -s "$root/assets" "$work/assets"
start=$(date +%s)
array_id="$(sbatch --parsable --output="$work/log/array_%a.out" "$work/array.sh")"
merge_id="$(sbatch --parsable --dependency=afterok:"$array_id" --output="$work/log/merge.out" \
  "$work/merge.sh")"
echo "submitted array $array_id and merge $merge_id"
while squeue -h -j "$array_id,$merge_id" 2> /dev/null | grep -q .; do
  if squeue -h -j "$merge_id" -o %r 2> /dev/null | grep -q DependencyNeverSatisfied; then
    echo "slurm-local-test: a shard failed, so the merge never ran; job output:" >&2
    tail -5 "$work/log/"*.out >&2 || true
    exit 1
  fi
  sleep 2
done
echo "jobs done in $(($(date +%s) - start)) s"
if [ ! -f results/precontact_nav/all/summary.json ]; then
  echo "slurm-local-test: the merge wrote no summary; job output:" >&2
  tail -20 "$work/log/"*.out >&2 || true
  exit 1
fi
shards=$(ls -d results/precontact_nav/shard_* | wc -l)
[ "$shards" -eq 3 ] || { echo "slurm-local-test: $shards shard folders, expected 3" >&2; exit 1; }

# ---- the unsharded run, and the comparison ------------------------------------------------
args="$(grep -o 'prenav_sim config/[^\\]*' "$work/array.sh" | head -1)"
# shellcheck disable=SC2086
$args --out results/precontact_nav/unsharded > "$work/log/unsharded.out"
/usr/bin/python3 - results/precontact_nav/all results/precontact_nav/unsharded << 'EOF'
import json, os, sys
a, b = sys.argv[1], sys.argv[2]
def summary(d):
    j = json.load(open(os.path.join(d, "summary.json")))
    for k in ("wall_s", "update_latency_ms", "shard", "shards", "merged_from"):
        j.pop(k, None)
    return j
def rows(path):
    out = []
    for line in open(path):
        if line.startswith("#"):
            continue
        out.append(line.rstrip("\n").split(","))
    return out
bad = 0
sa, sb = summary(a), summary(b)
for k in sorted(set(sa) | set(sb)):
    if sa.get(k) != sb.get(k):
        print(f"summary.{k}: merged {sa.get(k)!r} unsharded {sb.get(k)!r}")
        bad += 1
files = sorted(os.listdir(os.path.join(b, "runs")))
if sorted(os.listdir(os.path.join(a, "runs"))) != files:
    print("the run files differ"); bad += 1
n = 0
for f in files:
    ra, rb = rows(os.path.join(a, "runs", f)), rows(os.path.join(b, "runs", f))
    lat = ra[0].index("latency_ms")
    for x, y in zip(ra, rb):
        n += 1
        if x[:lat] + x[lat + 1:] != y[:lat] + y[lat + 1:]:
            bad += 1
    bad += len(ra) != len(rb)
print(f"compared the summaries and {len(files)} run files ({n} rows): {bad} differences")
sys.exit(1 if bad else 0)
EOF
echo "slurm-local-test: README's array of 3 shards, merged, equals the unsharded run"
