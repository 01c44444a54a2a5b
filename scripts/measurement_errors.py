#!/usr/bin/env python3
"""The image update's own errors, apart from the filter: reads the run CSVs of a prenav_sim
output folder (the meas_ columns) and reports, per axis of the measurement (camera axes,
geo::RelativePose's perturbation), the RMS error, the spread of the per-run means (the part
that repeats frame after frame: biases from the calibration and the airframe), the spread about
each run's mean (the frame-to-frame part), the sigmas the estimator gave (R alone, and R plus
the consider parameters' share), and the lag-1 correlation of the frame-to-frame part.

With --pose-bias it also prints the filter.consider pose bias that makes the sigmas cover the
per-run means (run it on an ensemble with another seed than the one you report, with the pose
bias 0): the per-run means less what the calibration and scale consider parameters already
carry, sqrt(max(0, runmean^2 - (sigmaTot^2 - sigmaR^2))). The frame-to-frame part (within,
lag1) is for reading: the filter's NIS tells whether R and the lead model carry it.

A run with fewer than --min-measurements measurements after --skip-s did not track (it lost
the tanker, or never acquired it): it says nothing about the tracking errors, is left out and
named.

Usage: measurement_errors.py OUT_DIR [--pose-bias] [--skip-s 5] [--min-measurements 10]
"""
import argparse
import csv
import glob
import math
import os
import sys

AXES = ["x_m", "y_m", "z_m", "rx_deg", "ry_deg", "rz_deg"]


def read_runs(out_dir, skip_s):
    runs = []
    for path in sorted(glob.glob(os.path.join(out_dir, "runs", "run_*.csv"))):
        with open(path, newline="") as f:
            rows = [r for r in csv.reader(line for line in f if not line.startswith("#"))]
        head, body = rows[0], rows[1:]
        if "meas_err_x_m" not in head:
            sys.exit(f"{path}: no meas_ columns (a run file of an older prenav_sim)")
        col = {name: i for i, name in enumerate(head)}
        t0 = float(body[0][col["t_s"]]) if body else 0.0
        samples = []
        for r in body:
            if float(r[col["t_s"]]) - t0 < skip_s:
                continue
            e = [float(r[col["meas_err_" + a]]) for a in AXES]
            if any(math.isnan(v) for v in e):
                continue
            sr = [float(r[col["meas_sigma_R_" + a]]) for a in AXES]
            st = [float(r[col["meas_sigma_" + a]]) for a in AXES]
            samples.append((e, sr, st))
        runs.append((os.path.basename(path), samples))
    return runs


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out_dir")
    ap.add_argument("--pose-bias", action="store_true")
    ap.add_argument("--skip-s", type=float, default=5.0,
                    help="leave out the first seconds of each run (acquisition)")
    ap.add_argument("--min-measurements", type=int, default=10,
                    help="leave out runs with fewer measurements (runs that did not track)")
    a = ap.parse_args()
    all_runs = read_runs(a.out_dir, a.skip_s)
    for name, r in all_runs:
        if len(r) < max(2, a.min_measurements):
            print(f"left out {name}: {len(r)} measurement(s) after the first {a.skip_s:g} s")
    runs = [r for _, r in all_runs if len(r) >= max(2, a.min_measurements)]
    if not runs:
        sys.exit("no measurements")
    n = sum(len(r) for r in runs)
    print(f"{len(runs)} runs, {n} measurements (after the first {a.skip_s:g} s)")
    print(f"{'axis':>8} {'rms':>9} {'runmean':>9} {'within':>9} {'sigmaR':>9} {'sigmaTot':>9} "
          f"{'lag1':>6}")
    bias = []
    for k, axis in enumerate(AXES):
        sq = sum(e[k] ** 2 for r in runs for e, _, _ in r) / n
        means = [sum(e[k] for e, _, _ in r) / len(r) for r in runs]
        run_sd = math.sqrt(sum(m * m for m in means) / len(means))
        within = [e[k] - m for r, m in zip(runs, means) for e, _, _ in r]
        w_sd = math.sqrt(sum(v * v for v in within) / len(within))
        sr = math.sqrt(sum(s[k] ** 2 for r in runs for _, s, _ in r) / n)
        st = math.sqrt(sum(s[k] ** 2 for r in runs for _, _, s in r) / n)
        num = den = 0.0
        for r, m in zip(runs, means):
            d = [e[k] - m for e, _, _ in r]
            num += sum(d[i] * d[i + 1] for i in range(len(d) - 1))
            den += sum(v * v for v in d)
        lag1 = num / den if den > 0 else float("nan")
        print(f"{axis:>8} {math.sqrt(sq):9.4f} {run_sd:9.4f} {w_sd:9.4f} {sr:9.4f} {st:9.4f} "
              f"{lag1:6.2f}")
        bias.append(math.sqrt(max(0.0, run_sd ** 2 - (st * st - sr * sr))))
    if a.pose_bias:
        print("pose_bias_sigma_m:   [" + ", ".join(f"{b:.3f}" for b in bias[:3]) + "]")
        print("pose_bias_sigma_deg: [" + ", ".join(f"{b:.3f}" for b in bias[3:]) + "]")

if __name__ == "__main__":
    main()
