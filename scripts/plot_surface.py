#!/usr/bin/python3
"""Plots the CSV files prenav_surface writes: 1D sweeps as line plots (angles and
translations, as the thesis's figures 4.1/4.7/4.14) and 2D surfaces as heat maps.

Usage: /usr/bin/python3 scripts/plot_surface.py OUT_DIR
"""
import csv
import glob
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def plot_sweep(path):
    rows = list(csv.DictReader(open(path)))
    name = os.path.basename(path)[:-4]
    fig, axes = plt.subplots(1, 2, figsize=(11, 4))
    for ax, dofs, unit in ((axes[0], ("roll", "pitch", "yaw"), "deg"),
                           (axes[1], ("x", "y", "z"), "ft")):
        for d in dofs:
            v = [float(r["value"]) for r in rows if r["dof"] == d]
            s = [float(r["score"]) for r in rows if r["dof"] == d]
            ax.plot(v, s, label=d)
        ax.set_xlabel(f"perturbation ({unit})")
        ax.set_ylabel("error")
        ax.legend()
        ax.grid(True, alpha=0.3)
    fig.suptitle(name)
    fig.tight_layout()
    fig.savefig(path[:-4] + ".png", dpi=100)
    plt.close(fig)


def plot_surface(path):
    with open(path) as f:
        reader = csv.reader(f)
        header = next(reader)
        data = np.array([[float(x) for x in r] for r in reader if r])
    a, b = np.unique(data[:, 0]), np.unique(data[:, 1])
    z = data[:, 2].reshape(len(a), len(b))
    z = np.where(np.isfinite(z), z, np.nan)
    unit = lambda d: "ft" if d in ("x", "y", "z") else "deg"  # noqa: E731
    fig, ax = plt.subplots(figsize=(6, 5))
    m = ax.pcolormesh(b, a, z, shading="auto", cmap="viridis")
    ax.contour(b, a, z, levels=15, colors="w", linewidths=0.4)
    i, j = np.unravel_index(np.nanargmin(z), z.shape)
    ax.plot(b[j], a[i], "r+", markersize=12, label="minimum")
    ax.plot(0, 0, "wx", markersize=8, label="truth")
    ax.set_xlabel(f"{header[1]} ({unit(header[1])})")
    ax.set_ylabel(f"{header[0]} ({unit(header[0])})")
    ax.legend(loc="upper right", fontsize=8)
    fig.colorbar(m, ax=ax, label="error")
    ax.set_title(os.path.basename(path)[:-4])
    fig.tight_layout()
    fig.savefig(path[:-4] + ".png", dpi=100)
    plt.close(fig)


def main():
    if len(sys.argv) != 2:
        sys.stderr.write("usage: plot_surface.py OUT_DIR\n")
        return 2
    out = sys.argv[1]
    for p in sorted(glob.glob(os.path.join(out, "sweep_*.csv"))):
        plot_sweep(p)
    for p in sorted(glob.glob(os.path.join(out, "surface_*.csv"))):
        plot_surface(p)
    return 0


if __name__ == "__main__":
    sys.exit(main())
