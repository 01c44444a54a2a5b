#!/usr/bin/python3
"""Plots of a prenav_sim output folder, like the thesis's figures 4.19-4.35.

    /usr/bin/python3 scripts/plot_sim.py OUT_DIR

Reads OUT_DIR/runs/run_*.csv and OUT_DIR/summary.json and writes OUT_DIR/plots/:
  position_error.png     relative position error in the wing body frame, in two columns:
                         acquisition (from the start to the ensemble's tracking start, full
                         scale) and tracking (from the last run's first accepted frame on, the
                         scale of the tracking error: samples beyond it are counted on the
                         panel, not drawn off the page): the sample functions (blue dotted),
                         the ensemble mean (green), mean +/- 1 sigma of the ensemble (red) and
                         the filter's RMS 3 sigma (black dashed)
  nis.png                each applied update's NIS (dots, one colour per run), the ensemble
                         mean per frame, the 95% bounds of one sample and of the ensemble mean
  update_status.png      per run (rows) and frame (columns): accepted, gated, no target, ...
  index.html             one page with the summary table and every plot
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

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import matplotlib

matplotlib.use("Agg")
import matplotlib.colors  # noqa: E402
import matplotlib.patches  # noqa: E402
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
    t_track = tracking_start(t, runs)
    acquisition_tracking(t, runs, t_track, sub, os.path.join(plots, "position_error.png"))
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
    nis_plot(t, runs, summary, sub, os.path.join(plots, "nis.png"))
    status_strip(t, runs, files, sub, os.path.join(plots, "update_status.png"))
    from plot_page import write_page  # noqa: E402 (beside this script)
    write_page(out, summary, t_track, sorted(os.listdir(plots)))
    return 0


def tracking_start(t, runs):
    """The time from which every run tracks: the latest run's first accepted frame (None when
    a run never had one: then there is no tracking window for the ensemble)."""
    latest = None
    for r in runs:
        ok = [i for i, st in enumerate(r["status"]) if st == "ok"]
        if not ok:
            return None
        latest = t[ok[0]] if latest is None else max(latest, t[ok[0]])
    return latest


def acquisition_tracking(t, runs, t_track, sub, path):
    keys = ["err_x_m", "err_y_m", "err_z_m"]
    sigmas = ["sigma_x_m", "sigma_y_m", "sigma_z_m"]
    labels = ["x (m)", "y (m)", "z (m)"]
    two = t_track is not None and t_track < t[-1]
    fig, axes = plt.subplots(3, 2 if two else 1, figsize=(12 if two else 8, 8), squeeze=False,
                             gridspec_kw={"width_ratios": [1, 2.2]} if two else None)
    for i, key in enumerate(keys):
        samples = ensemble(runs, key)
        fsig = ensemble(runs, sigmas[i])
        three = 3.0 * np.sqrt((fsig ** 2).mean(axis=0))
        end = np.searchsorted(t, t_track, side="right") + 1 if two else len(t)
        ax = axes[i][0]
        plot_samples(ax, t[:end], samples[:, :end], labels[i], True)
        ax.plot(t[:end], three[:end], color="black", linestyle="--", linewidth=1.0,
                label="filter $\\pm 3\\sigma$")
        ax.plot(t[:end], -three[:end], color="black", linestyle="--", linewidth=1.0)
        if not two:
            continue
        ax = axes[i][1]
        sel = t >= t_track
        ts, ss = t[sel], samples[:, sel]
        plot_samples(ax, ts, ss, "", True)
        ax.plot(ts, three[sel], color="black", linestyle="--", linewidth=1.0,
                label="filter $\\pm 3\\sigma$ (RMS over runs)")
        ax.plot(ts, -three[sel], color="black", linestyle="--", linewidth=1.0)
        # The scale of the tracking error: the bulk of the samples (98%) and the typical 3
        # sigma (the median over time); a run that slips for a few frames (2% of 30 runs x 60
        # frames is 36 samples), and the ensemble's sigma while it does, show as a count on
        # the panel instead of flattening the rest.
        bulk = np.nanpercentile(np.abs(ss), 98.0) if np.isfinite(ss).any() else 1.0
        sig = np.nanmedian(three[sel]) if np.isfinite(three[sel]).any() else 0.0
        span = 1.25 * max(bulk, sig)
        if span > 0:
            ax.set_ylim(-span, span)
            beyond = np.abs(ss) > span
            if beyond.any():
                n = int(beyond.sum())
                ax.text(0.01, 0.03, "%d sample%s beyond the scale (largest %.3g m)"
                        % (n, "" if n == 1 else "s", float(np.nanmax(np.abs(ss)))),
                        transform=ax.transAxes, fontsize=8, color="darkred")
    if two:
        axes[0][0].set_title("acquisition (to %.0f s)" % t_track, fontsize=10)
        axes[0][1].set_title("tracking (from %.0f s: every run's first accepted frame)" % t_track,
                             fontsize=10)
        axes[0][1].legend(loc="upper right", fontsize=7)
    else:
        axes[0][0].legend(loc="upper right", fontsize=7)
    for ax in axes[-1]:
        ax.set_xlabel("time (s)")
    fig.suptitle("Relative position error, wing body frame, true minus estimate (%s)" % sub,
                 fontsize=11)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def nis_plot(t, runs, summary, sub, path):
    nis = ensemble(runs, "nis")
    if not np.isfinite(nis).any():
        return
    fig, ax = plt.subplots(figsize=(8, 3.8))
    cmap = plt.get_cmap("tab20")
    for k, row in enumerate(nis):
        ok = np.isfinite(row)
        ax.plot(t[ok], row[ok], ".", markersize=3, color=cmap(k % 20), alpha=0.7)
    with np.errstate(invalid="ignore"):
        count = np.isfinite(nis).sum(axis=0)
        mean = np.where(count > 0, np.nansum(nis, axis=0) / np.maximum(count, 1), np.nan)
    ax.plot(t, mean, color="black", linewidth=1.4, label="ensemble mean per frame")
    n = summary.get("nis", {})
    lo, hi = n.get("sample_lower", n.get("lower")), n.get("sample_upper", n.get("upper"))
    if lo is not None and hi is not None:
        ax.axhline(lo, color="red", linestyle="--", linewidth=1.0, label="95% of one sample")
        ax.axhline(hi, color="red", linestyle="--", linewidth=1.0)
    # The ensemble mean of a frame averages count samples: its own 95% bounds shrink with it.
    if n.get("dof") and count.max() > 1:
        try:
            from scipy.stats import chi2  # optional: Debian python3-scipy
            c = count.max()
            ax.axhspan(chi2.ppf(0.025, n["dof"] * c) / c, chi2.ppf(0.975, n["dof"] * c) / c,
                       color="green", alpha=0.12, label="95%% of the mean of %d" % c)
        except ImportError:
            pass
    ax.axhline(n.get("dof", 6), color="grey", linewidth=0.8)
    ax.set_yscale("log")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("NIS (6 dof)")
    ax.set_title("NIS of the applied image updates (%s)" % sub, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# nav/outcome.hpp's names: accepted green, refused by the gate orange, the search's failures
# reds, frames not measured greys and blues.
STATUS_COLOURS = {"ok": "#2ca02c", "gated": "#ff7f0e", "occluded": "#9467bd",
                  "lost_target": "#d62728", "iteration_cap": "#8b0000",
                  "all_tiles_empty": "#e377c2", "unobservable": "#bcbd22",
                  "covariance_not_pd": "#000000", "no_target": "#7f7f7f",
                  "repeated_frame": "#8c564b", "invalid_frame": "#393b79", "bad_image": "#5254a3",
                  "dropout": "#17becf", "pending": "#c7c7c7", "dropped_busy": "#9edae5",
                  "too_old": "#6b6ecf", "too_late": "#9c9ede", "parts_disagree": "#bd9e39", "none": "#ffffff"}


def status_strip(t, runs, files, sub, path):
    names = sorted({st for r in runs for st in r["status"]} - {"none"})
    if not names:
        return
    order = [n for n in STATUS_COLOURS if n in names] + [n for n in names
                                                         if n not in STATUS_COLOURS]
    index = {n: i + 1 for i, n in enumerate(order)}
    grid = np.array([[index.get(st, 0) for st in r["status"]] for r in runs])
    colours = ["#ffffff"] + [STATUS_COLOURS.get(n, "#000000") for n in order]
    cmap = matplotlib.colors.ListedColormap(colours)
    fig, ax = plt.subplots(figsize=(11, 1.6 + 0.16 * len(runs)))
    ax.imshow(grid, aspect="auto", interpolation="nearest", cmap=cmap, vmin=-0.5,
              vmax=len(colours) - 0.5, extent=[t[0] - 0.5, t[-1] + 0.5, len(runs) - 0.5, -0.5])
    labels = [os.path.basename(f)[4:8] for f in files]
    step = max(1, len(runs) // 15)
    ax.set_yticks(range(0, len(runs), step))
    ax.set_yticklabels(labels[::step], fontsize=7)
    ax.set_ylabel("run")
    ax.set_xlabel("time (s)")
    counts = {n: int((grid == index[n]).sum()) for n in order}
    handles = [matplotlib.patches.Patch(color=STATUS_COLOURS.get(n, "#000000"),
                                        label="%s (%d)" % ("accepted" if n == "ok" else n,
                                                           counts[n])) for n in order]
    ax.legend(handles=handles, fontsize=7, loc="center left", bbox_to_anchor=(1.01, 0.5),
              frameon=False)
    ax.set_title("Image update per frame (%s)" % sub, fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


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
