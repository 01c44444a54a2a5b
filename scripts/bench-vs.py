#!/usr/bin/env python3
"""Paired image-update latency: two builds of test/bench/update_bench, run in turn.

The machines this project is measured on are shared and their speed drifts by 3-4x within
minutes, so a latency means something only as a ratio against a baseline measured beside it:
this runs NEW and OLD alternately (NEW OLD NEW OLD ...), takes each benchmark's figures from
Google Benchmark's JSON, and prints per benchmark the medians of both and the median of the
pair-by-pair ratios NEW/OLD. Not in CI (minutes of wall time).

  scripts/bench-vs.py --old ../base/build/test/bench_update_bench \
      --new build/test/bench_update_bench --filter 'BM_ImageUpdate/3/[01]/1' --rounds 5

Counters (update_bench.cpp): p50_ms, p95_ms (wall latency of the updates), cpu_ms (mean CPU
time of an update, the benchmark's own), iter (renders per update), err_m, err_deg (mean error
of the results), fail (fraction refused).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys

KEYS = ["p50_ms", "p95_ms", "cpu_ms", "iter", "err_m", "err_deg", "err95_m", "fail"]


def run(binary, flt, min_time, env):
    out = subprocess.run(
        [binary, f"--benchmark_filter={flt}", "--benchmark_format=json",
         f"--benchmark_min_time={min_time}"],
        check=True, capture_output=True, text=True, env=env).stdout
    res = {}
    for b in json.loads(out)["benchmarks"]:
        row = {k: b[k] for k in KEYS if k in b}
        row["cpu_ms"] = b["cpu_time"] if b.get("time_unit") == "ms" else b["cpu_time"] * 1e-6
        res[b["name"]] = row
    return res


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--old", required=True, help="baseline bench_update_bench")
    ap.add_argument("--new", required=True, help="bench_update_bench under test")
    ap.add_argument("--filter", default="BM_ImageUpdate/3/[01]/1")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--min-time", default="2", help="--benchmark_min_time per run (s)")
    a = ap.parse_args()
    for b in (a.old, a.new):
        if not os.access(b, os.X_OK):
            print(f"bench-vs.py: {b}: not an executable", file=sys.stderr)
            return 2
    env = dict(os.environ)
    env.setdefault("LP_NUM_THREADS", "0")
    runs = {"new": [], "old": []}
    for i in range(a.rounds):
        for which, b in (("new", a.new), ("old", a.old)):
            runs[which].append(run(b, a.filter, a.min_time, env))
        print(f"round {i + 1}/{a.rounds} done", file=sys.stderr)
    for name in runs["new"][0]:
        print(name)
        print(f"  {'':8s} {'new':>10s} {'old':>10s} {'new/old':>8s}  (medians; ratio: median of pairs)")
        for k in KEYS:
            nv = [r[name][k] for r in runs["new"] if k in r[name]]
            ov = [r[name][k] for r in runs["old"] if name in r and k in r[name]]
            if not nv or not ov:
                continue
            pairs = [n / o for n, o in zip(nv, ov) if o != 0]
            ratio = f"{statistics.median(pairs):8.3f}" if pairs else "       -"
            print(f"  {k:8s} {statistics.median(nv):10.4g} {statistics.median(ov):10.4g} {ratio}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
