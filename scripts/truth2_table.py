#!/usr/bin/env python3
"""The table of scripts/truth2-check.sh: for each scenario and each truth generator, the
ensemble of prenav_replay outputs (REPLAY_DIR/runs/run_0000.csv, one replay per seed) pooled
into NEES and NIS means with the 95% bounds of the ensemble mean, RMS from 10 s (all runs
and the runs that accepted a frame), the RMS of each position axis's error over its filter
sigma from 10 s (1 where the covariance fits, below 1 where it is conservative), the runs
with no frame accepted and the accepted fraction.

  truth2_table.py WORK_DIR      (WORK_DIR/<scenario>/<seed>/{own,truth2}/ as the check writes)

Bounds, as prenav's summary states them: the NEES mean over N runs at an epoch is chi2(6N)/N,
so its 95% bounds are chi2inv(0.025|0.975, 6N)/N; the NIS samples of all accepted updates are
taken as independent, chi2inv(p, 6M)/M for M of them. Quantiles by Wilson-Hilferty (relative
error below 1e-3 for 6N >= 30). Every replay's own summary.json is checked to give the same
per-run NEES and NIS means as its CSV read here (t > 0, the summary's rule)."""
import csv
import json
import math
import os
import sys

Z975 = 1.959963984540054


def chi2_quantile(z, k):
    """Wilson-Hilferty: chi2 quantile of k degrees of freedom at the normal quantile z."""
    a = 2.0 / (9.0 * k)
    return k * (1.0 - a + z * math.sqrt(a)) ** 3


def read_run(replay_dir):
    path = os.path.join(replay_dir, "runs", "run_0000.csv")
    with open(path) as f:
        rows = list(csv.DictReader(line for line in f if not line.startswith("# ")))

    def num(r, k):
        v = r[k]
        return float(v) if v not in ("", "nan", "NaN") else math.nan

    nees = [num(r, "nees") for r in rows if float(r["t_s"]) > 0]
    nis = [num(r, "nis") for r in rows if float(r["t_s"]) > 0]
    nees = [x for x in nees if math.isfinite(x)]
    nis = [x for x in nis if math.isfinite(x)]
    steady = [[num(r, k) for k in ("err_x_m", "err_y_m", "err_z_m")] for r in rows
              if float(r["t_s"]) >= 10.0]
    sigma = [[num(r, k) for k in ("sigma_x_m", "sigma_y_m", "sigma_z_m")] for r in rows
             if float(r["t_s"]) >= 10.0]
    normalised = [[e / s for e, s in zip(er, sr)] for er, sr in zip(steady, sigma)]
    frames = [r["status"] for r in rows if r["status"] not in ("none", "")]
    with open(os.path.join(replay_dir, "summary.json")) as f:
        s = json.load(f)
    for name, xs in (("nees", nees), ("nis", nis)):
        want = s[name]["mean"]
        got = sum(xs) / len(xs) if xs else None
        if (want is None) != (got is None) or (got is not None and abs(got - want) > 1e-9 * max(1, abs(want))):
            sys.exit(f"truth2_table: {path}: {name} mean {got} but summary.json says {want}")
    return {"nees": nees, "nis": nis, "steady": steady, "normalised": normalised, "frames": frames,
            "divergent": s["integrity"]["divergent_runs"]}


def pooled(runs):
    n = len(runs)
    nees = [x for r in runs for x in r["nees"]]
    nis = [x for r in runs for x in r["nis"]]
    m = len(nis)
    def rms(rs):
        steady = [e for r in rs for e in r["steady"]]
        if not steady:
            return [math.nan] * 3
        return [math.sqrt(sum(e[k] ** 2 for e in steady) / len(steady)) for k in range(3)]

    acquired = [r for r in runs if "ok" in r["frames"]]
    z = [e for r in runs for e in r["normalised"]]
    z_rms = [math.sqrt(sum(e[k] ** 2 for e in z) / len(z)) if z else math.nan for k in range(3)]
    frames = [f for r in runs for f in r["frames"]]
    return {
        "runs": n,
        "nees": sum(nees) / len(nees),
        "nees_bounds": (chi2_quantile(-Z975, 6 * n) / n, chi2_quantile(Z975, 6 * n) / n),
        "nis": sum(nis) / m if m else math.nan,
        "nis_bounds": (chi2_quantile(-Z975, 6 * m) / m, chi2_quantile(Z975, 6 * m) / m)
        if m else (math.nan, math.nan),
        "rms": rms(runs),
        "never_acquired": n - len(acquired),
        "error_over_sigma_rms": z_rms,
        "rms_acquired": rms(acquired),
        "accepted": sum(f == "ok" for f in frames),
        "frames": len(frames),
        "divergent": sum(r["divergent"] for r in runs),
    }


def verdict(x, b):
    if not math.isfinite(x):
        return "-"
    return "inside" if b[0] <= x <= b[1] else ("LOW" if x < b[0] else "HIGH")


def main(argv):
    if len(argv) != 1 or not os.path.isdir(argv[0]):
        sys.exit("usage: truth2_table.py WORK_DIR (a folder scripts/truth2-check.sh wrote)")
    work = argv[0]
    print("| scenario | truth frames | runs | accepted | runs with no frame accepted | "
          "RMS from 10 s x / y / z (m) | the same, runs that acquired | "
          "error / sigma RMS from 10 s x / y / z | "
          "NEES [95% bounds of the mean] | NIS [95% bounds of the mean] | divergent |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    out = {}
    for scenario in sorted(os.listdir(work)):
        sdir = os.path.join(work, scenario)
        if not os.path.isdir(sdir):
            continue
        # the same seeds for both generators: those whose two replays are complete
        seeds = sorted(d for d in os.listdir(sdir) if d.isdigit() and all(
            os.path.isfile(os.path.join(sdir, d, g, "summary.json")) for g in ("own", "truth2")))
        for gen, label in (("own", "prenav's truth pipeline"), ("truth2", "truth2 (Embree)")):
            runs = [read_run(os.path.join(sdir, s, gen)) for s in seeds]
            if not runs:
                continue
            p = pooled(runs)
            out[f"{scenario}/{gen}"] = p
            print(f"| {scenario} | {label} | {p['runs']} | {p['accepted']}/{p['frames']} "
                  f"({100.0 * p['accepted'] / max(p['frames'], 1):.0f}%) | "
                  f"{p['never_acquired']} | "
                  f"{p['rms'][0]:.3f} / {p['rms'][1]:.3f} / {p['rms'][2]:.3f} | "
                  f"{p['rms_acquired'][0]:.3f} / {p['rms_acquired'][1]:.3f} / "
                  f"{p['rms_acquired'][2]:.3f} | "
                  f"{p['error_over_sigma_rms'][0]:.2f} / {p['error_over_sigma_rms'][1]:.2f} / "
                  f"{p['error_over_sigma_rms'][2]:.2f} | "
                  f"{p['nees']:.2f} [{p['nees_bounds'][0]:.2f}, {p['nees_bounds'][1]:.2f}] "
                  f"{verdict(p['nees'], p['nees_bounds'])} | "
                  f"{p['nis']:.2f} [{p['nis_bounds'][0]:.2f}, {p['nis_bounds'][1]:.2f}] "
                  f"{verdict(p['nis'], p['nis_bounds'])} | {p['divergent']} |")
    with open(os.path.join(work, "table.json"), "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main(sys.argv[1:])
