#!/usr/bin/python3
"""Plots of a prenav_sim output folder, like the thesis's figures 4.19-4.35.

    /usr/bin/python3 scripts/plot_sim.py OUT_DIR

Reads OUT_DIR/runs/run_*.csv and OUT_DIR/summary.json and writes OUT_DIR/plots/:
  position_error.png     relative position error in the wing body frame: the sample functions
                         (blue dotted), the ensemble mean (green), mean +/- 1 sigma of the
                         ensemble (red) and the filter's RMS 1-sigma (black dashed)
  position_residuals.png position residuals N, E, D (estimate minus truth): samples and mean
  attitude_residuals.png relative attitude residuals roll, pitch, yaw: samples and mean
  nees.png               ensemble-mean NEES with its 95% chi-square bounds
  integrity_diagram.png  the Stanford diagram: every epoch's radial error against its radial
                         protection level (2-D histogram, log counts), the alert limit, and the
                         regions: nominal, misleading (MI), hazardously misleading (HMI: error
                         beyond the PL while no alert), unavailable (PL above the AL)
Uses matplotlib and numpy (Debian python3-matplotlib, python3-numpy; install-deps.sh).
"""
import csv
import glob
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_run(path):
    with open(path, newline="") as f:
        rows = [line for line in f if not line.startswith("#")]
    reader = csv.DictReader(rows)
    data = {}
    for row in reader:
        for key, value in row.items():
            data.setdefault(key, []).append(value)
    out = {}
    for key, values in data.items():
        if key in ("status", "fault"):
            out[key] = values
        else:
            out[key] = np.array([float(v) for v in values])
    return out


def ensemble(runs, key):
    return np.vstack([r[key] for r in runs])


def plot_samples(ax, t, samples, label, with_sigma, filter_sigma=None):
    for s in samples:
        ax.plot(t, s, color="tab:blue", linestyle=":", linewidth=0.8, alpha=0.7)
    mean = samples.mean(axis=0)
    ax.plot(t, mean, color="green", linewidth=1.8, label="ensemble mean")
    if with_sigma and samples.shape[0] > 1:
        sd = samples.std(axis=0, ddof=1)
        ax.plot(t, mean + sd, color="red", linewidth=1.2, label="mean $\\pm 1\\sigma$")
        ax.plot(t, mean - sd, color="red", linewidth=1.2)
    if filter_sigma is not None:
        fs = np.sqrt((filter_sigma ** 2).mean(axis=0))
        ax.plot(t, fs, color="black", linestyle="--", linewidth=1.0, label="filter $\\pm 1\\sigma$")
        ax.plot(t, -fs, color="black", linestyle="--", linewidth=1.0)
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)


def figure(t, runs, keys, labels, title, path, with_sigma, sigma_keys=None, ylim_from=None):
    fig, axes = plt.subplots(len(keys), 1, figsize=(8, 8), sharex=True)
    for i, (key, label) in enumerate(zip(keys, labels)):
        samples = ensemble(runs, key)
        fsig = ensemble(runs, sigma_keys[i]) if sigma_keys else None
        plot_samples(axes[i], t, samples, label, with_sigma, fsig)
        # Zoom past the initial transient (the initial covariance is metres wide).
        if ylim_from is not None and len(t) > 2:
            sel = t >= ylim_from
            span = np.abs(samples[:, sel]).max() if sel.any() else 1.0
            if fsig is not None and sel.any():
                span = max(span, np.sqrt((fsig[:, sel] ** 2).mean(axis=0)).max())
            if span > 0:
                axes[i].set_ylim(-1.3 * span, 1.3 * span)
    axes[0].set_title(title)
    axes[0].legend(loc="upper right", fontsize=8)
    axes[-1].set_xlabel("time (s)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        sys.stderr.write(__doc__)
        return 2
    out = sys.argv[1]
    files = sorted(glob.glob(os.path.join(out, "runs", "run_*.csv")))
    if not files:
        sys.stderr.write("plot_sim.py: no run files in %s/runs\n" % out)
        return 2
    runs = [read_run(f) for f in files]
    summary = {}
    if os.path.exists(os.path.join(out, "summary.json")):
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
    name = summary.get("scenario", os.path.basename(os.path.normpath(out)))
    t = runs[0]["t_s"] - runs[0]["t_s"][0]
    plots = os.path.join(out, "plots")
    os.makedirs(plots, exist_ok=True)
    first_update = 1.0 if len(t) > 1 else None
    sub = "%s, %d runs" % (name, len(runs))
    figure(t, runs, ["err_x_m", "err_y_m", "err_z_m"], ["x (m)", "y (m)", "z (m)"],
           "Relative position error, wing body frame (%s)" % sub,
           os.path.join(plots, "position_error.png"), True,
           ["sigma_x_m", "sigma_y_m", "sigma_z_m"], ylim_from=first_update)
    figure(t, runs, ["res_n_m", "res_e_m", "res_d_m"], ["North (m)", "East (m)", "Down (m)"],
           "Position residuals, estimate minus truth (%s)" % sub,
           os.path.join(plots, "position_residuals.png"), False, ylim_from=first_update)
    figure(t, runs, ["res_roll_deg", "res_pitch_deg", "res_yaw_deg"],
           ["roll (deg)", "pitch (deg)", "yaw (deg)"],
           "Relative attitude residuals, estimate minus truth (%s)" % sub,
           os.path.join(plots, "attitude_residuals.png"), False, ylim_from=first_update)

    nees = ensemble(runs, "nees").mean(axis=0)
    fig, ax = plt.subplots(figsize=(8, 3.5))
    ax.plot(t[1:], nees[1:], color="tab:blue", label="ensemble-mean NEES (6 dof)")
    n = summary.get("nees", {})
    if "lower" in n and "upper" in n:
        ax.axhline(n["lower"], color="red", linestyle="--", label="95% bounds")
        ax.axhline(n["upper"], color="red", linestyle="--")
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_title("NEES (%s)" % sub)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(plots, "nees.png"), dpi=110)
    plt.close(fig)
    if "pl_radial_m" in runs[0]:
        stanford_diagram(runs, sub, os.path.join(plots, "integrity_diagram.png"))
    return 0


def stanford_diagram(runs, sub, path):
    err = np.concatenate([np.sqrt(r["err_x_m"] ** 2 + r["err_y_m"] ** 2 + r["err_z_m"] ** 2)
                          for r in runs])
    pl = np.concatenate([r["pl_radial_m"] for r in runs])
    al = np.concatenate([r["alert_limit_m"] for r in runs])
    alert = np.concatenate([r["integrity_alert"] for r in runs]) > 0.5
    keep = np.isfinite(err) & np.isfinite(pl) & (pl > 0) & (err > 0)
    if not keep.any():
        return
    err, pl, al, alert = err[keep], pl[keep], al[keep], alert[keep]
    top = max(np.max(err), np.max(pl), np.max(al)) * 1.5
    low = max(min(np.min(err), np.min(pl)) / 1.5, 1e-4)
    bins = np.logspace(np.log10(low), np.log10(top), 80)
    fig, ax = plt.subplots(figsize=(6.5, 6))
    h = ax.hist2d(pl, err, bins=[bins, bins], cmap="viridis", norm=matplotlib.colors.LogNorm())
    fig.colorbar(h[3], ax=ax, label="epochs")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.plot([low, top], [low, top], color="black", linewidth=1.0)
    a = float(np.median(al))
    ax.axvline(a, color="red", linewidth=1.0)
    ax.axhline(a, color="red", linewidth=1.0)
    hmi = int(np.sum((err > pl) & ~alert))
    mi = int(np.sum((err > pl) & (err <= a) & ~alert))
    unavailable = int(np.sum(alert))
    n = len(err)
    ax.text(0.03, 0.97, "HMI (error > PL, no alert): %d" % hmi, transform=ax.transAxes,
            va="top", fontsize=8, color="darkred")
    ax.text(0.03, 0.93, "of which MI (error < AL): %d" % mi, transform=ax.transAxes, va="top",
            fontsize=8)
    ax.text(0.97, 0.03, "alert / unavailable: %d (%.2f%%)" % (unavailable, 100.0 * unavailable / n),
            transform=ax.transAxes, ha="right", fontsize=8)
    ax.text(0.97, 0.07, "nominal: %d of %d epochs" % (int(np.sum((err <= pl) & ~alert)), n),
            transform=ax.transAxes, ha="right", fontsize=8)
    ax.set_xlabel("radial protection level (m)")
    ax.set_ylabel("radial position error (m)")
    ax.set_title("Stanford integrity diagram (%s)\nalert limit %.2g m" % (sub, a), fontsize=9)
    ax.set_xlim(low, top)
    ax.set_ylim(low, top)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.exit(main())
