#!/usr/bin/env python3
"""What each truth-frame effect does to the estimator (issue 12's proof table and plot).

From a realistic scenario (one with a sensor.image.truth block, config/scenarios/*_realistic
.yaml) it makes variants that differ only in the truth frames, runs prenav_sim on each and
collects their summaries:
  same_model   no truth block: frames drawn by the prediction's own renderer and model (the
               inverse crime; a unit-test fixture, shown for reference only)
  <effect>     the truth block with only that sub-block (airframe, ir, sensor, optics,
               background, motion)
  all          the scenario as shipped
The estimator's configuration (filter, consider parameters, image update) is the scenario's
in every variant. Every variant keeps the sensor's white noise (truth.sensor.noise_sigma):
without it the frames of a tanker held still are bit-identical from frame to frame, and the
navigator's repeated-frame check rightly refuses them as a stuck buffer (a real camera's
frames never repeat). With --sweep it also runs each effect alone at several multiples of its
magnitudes (sigmas, deflections, contrasts, noise...; correlation times and sky levels stay)
and draws the error and NEES against the multiple.

Outputs in OUT: table.md (markdown), results.json, and with --sweep sweep.png.

Usage: effects_table.py SCENARIO OUT [--runs 30] [--seed S] [--sim build/apps/prenav_sim]
                        [--sweep 0.5,1,2,4] [--sweep-runs 10] [--only same_model,all]
"""
import argparse
import copy
import json
import os
import re
import subprocess
import sys
import tempfile

import yaml

EFFECTS = ["airframe", "ir", "sensor", "optics", "background", "motion"]
# Keys whose values scale with an effect's magnitude (the others - correlation times,
# wavelengths, sky levels, supersampling, switches - do not).
SCALED = re.compile(r"(sigma|deflection|contrast|cover|dead_pixels|gradient)")


def scaled(block, k):
    out = {}
    for key, v in block.items():
        if isinstance(v, bool) or not SCALED.search(key):
            out[key] = v
        elif isinstance(v, list):
            out[key] = [x * k for x in v]
        elif key == "cloud_cover":
            out[key] = min(1.0, v * k)
        elif key == "dead_pixels":
            out[key] = int(round(v * k))
        else:
            out[key] = v * k
    return out


def white_noise(doc):
    return doc["sensor"]["image"]["truth"].get("sensor", {}).get("noise_sigma", 0.0)


def variant(doc, keep=None, k=1.0, drop_truth=False):
    d = copy.deepcopy(doc)
    img = d["sensor"]["image"]
    noise = white_noise(doc)
    if drop_truth:
        img.pop("truth", None)
        if noise > 0:
            img["noise_sigma"] = noise
        return d
    if keep is not None:
        truth = img["truth"]
        img["truth"] = {keep: scaled(truth[keep], k)} if keep in truth else {}
        if keep != "sensor" and noise > 0:
            img["truth"]["sensor"] = {"noise_sigma": noise}
    return d


def run(sim, doc, where, name, out, runs, seed):
    fd, path = tempfile.mkstemp(prefix=".effects_", suffix=".yaml", dir=where)
    with os.fdopen(fd, "w") as f:
        doc = copy.deepcopy(doc)
        doc["scenario"]["name"] = name
        yaml.safe_dump(doc, f, sort_keys=False)
    try:
        args = [sim, path, "--out", os.path.join(out, name), "--runs", str(runs), "--no-plots"]
        if seed is not None:
            args += ["--seed", str(seed)]
        subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    finally:
        os.remove(path)
    with open(os.path.join(out, name, "summary.json")) as f:
        return json.load(f)


def row(name, s):
    p = s["position_error_m"]
    a = s["attitude_error_deg"]
    n, i = s["nees"], s["nis"]
    integ = s["integrity"]
    att = s["updates"]["attempted"]
    acc = integ["accepted"]
    fmt3 = lambda v: " / ".join("—" if x is None else f"{x:.3f}" for x in v)
    nis = "—" if i["mean"] is None else f"{i['mean']:.2f} [{i['mean_lower']:.2f}, {i['mean_upper']:.2f}]"
    return (f"| {name} | {fmt3(p['rms'])} | {fmt3(p['rms_steady'])} | {fmt3(p['max_abs_mean'])} | "
            f"{fmt3(a['rms_steady'])} | {n['mean']:.2f} [{n['mean_lower']:.2f}, {n['mean_upper']:.2f}] | "
            f"{nis} | {acc}/{att} ({100.0 * acc / max(1, att):.0f}%) | {integ['divergent_runs']} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("out")
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=None)
    ap.add_argument("--sim", default="build/apps/prenav_sim")
    ap.add_argument("--only", default=None, help="comma-separated variants to run")
    ap.add_argument("--sweep", default=None, help="comma-separated magnitude multiples")
    ap.add_argument("--sweep-runs", type=int, default=10)
    a = ap.parse_args()
    with open(a.scenario) as f:
        doc = yaml.safe_load(f)
    if "truth" not in doc["sensor"]["image"]:
        sys.exit(f"{a.scenario}: no sensor.image.truth block")
    where = os.path.dirname(os.path.abspath(a.scenario))
    base = doc["scenario"]["name"]
    os.makedirs(a.out, exist_ok=True)
    names = ["same_model"] + [e for e in EFFECTS if e in doc["sensor"]["image"]["truth"]] + ["all"]
    if a.only:
        names = [n for n in names if n in a.only.split(",")]
    results = {}
    for n in names:
        d = variant(doc, drop_truth=True) if n == "same_model" else (
            doc if n == "all" else variant(doc, keep=n))
        results[n] = run(a.sim, d, where, f"{base}_{n}", a.out, a.runs, a.seed)
        print(f"{n}: done", flush=True)
    lines = [
        f"| {base} ({a.runs} runs) | RMS x / y / z (m) | from 10 s (m) | max \\|mean\\| (m) | "
        "attitude RMS from 10 s (deg) | NEES [95% of mean] | NIS [95% of mean] | accepted | "
        "divergent |",
        "|---|---|---|---|---|---|---|---|---|"]
    for n in names:
        label = "same-model frames (inverse crime)" if n == "same_model" else (
            "all effects (as shipped)" if n == "all" else f"{n} alone")
        if n not in ("all", "sensor") and white_noise(doc) > 0:
            label += f" + noise {white_noise(doc):g}"
        lines.append(row(label, results[n]))
    with open(os.path.join(a.out, "table.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print("\n".join(lines))
    sweep = {}
    if a.sweep:
        ks = [float(x) for x in a.sweep.split(",")]
        for e in EFFECTS:
            if e not in doc["sensor"]["image"]["truth"]:
                continue
            sweep[e] = []
            for k in ks:
                s = run(a.sim, variant(doc, keep=e, k=k), where, f"{base}_{e}_x{k:g}", a.out,
                        a.sweep_runs, a.seed)
                sweep[e].append({"k": k, "rms_steady": s["position_error_m"]["rms_steady"],
                                 "nees": s["nees"]["mean"], "nis": s["nis"]["mean"],
                                 "nees_bounds": [s["nees"]["mean_lower"], s["nees"]["mean_upper"]]})
                print(f"sweep {e} x{k:g}: done", flush=True)
        plot(sweep, os.path.join(a.out, "sweep.png"), base, a.sweep_runs)
    with open(os.path.join(a.out, "results.json"), "w") as f:
        json.dump({"variants": results, "sweep": sweep}, f, indent=1)


def plot(sweep, path, base, runs):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(11, 4.2))
    for e, pts in sweep.items():
        ks = [p["k"] for p in pts]
        worst = [max(v for v in p["rms_steady"] if v is not None) for p in pts]
        ax1.plot(ks, worst, "o-", label=e)
        ax2.plot(ks, [p["nees"] for p in pts], "o-", label=e)
    lo, hi = sweep[next(iter(sweep))][0]["nees_bounds"]
    ax2.axhspan(lo, hi, color="0.85", label="95% of the mean")
    for ax in (ax1, ax2):
        ax.set_xscale("log", base=2)
        ax.set_xlabel("effect magnitude (multiple of the shipped one)")
        ax.grid(True, which="both", alpha=0.3)
    ax1.set_ylabel("worst-axis position RMS from 10 s (m)")
    ax1.set_yscale("log")
    ax2.set_ylabel("NEES (6 DoF), ensemble mean")
    ax2.set_yscale("log")
    ax1.legend(fontsize=8)
    fig.suptitle(f"{base}: each effect alone, {runs} runs per point")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
