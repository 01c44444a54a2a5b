"""Per-approach figures: the path in the tanker frame (side and top) with the boom envelope,
and the navigation error and protection level against time."""
import os

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def approach(log, info, cfg, path):
    c = np.asarray(info["contact_receptacle_L_m"])
    R = cfg["metrics"]["envelope_radius_m"]
    fig, ax = plt.subplots(1, 3, figsize=(15, 4.5))
    r, e = log["r_true"], log["r_est"]
    for k, (i, j, name) in enumerate(((0, 2, "side: x aft <- -> fwd, z down"),
                                      (0, 1, "top: x, y right"))):
        ax[k].plot(r[:, i], r[:, j], label="true receptacle")
        ax[k].plot(e[:, i], e[:, j], "--", lw=0.8, label="estimate")
        ax[k].add_patch(plt.Circle((c[i], c[j]), R, fill=False, color="r", label="envelope"))
        ax[k].set_aspect("equal")
        ax[k].set_title(name)
        if j == 2:
            ax[k].invert_yaxis()
        ax[k].legend(fontsize=7)
    err = np.linalg.norm(e - r, axis=1)
    ax[2].semilogy(log["t"], np.maximum(err, 1e-4), label="|position error| m")
    ax[2].semilogy(log["t"], np.maximum(log["pl"], 1e-4), label="radial PL m")
    ax[2].set_xlabel("t s")
    ax[2].legend(fontsize=7)
    os.makedirs(os.path.dirname(path), exist_ok=True)
    fig.tight_layout()
    fig.savefig(path + ".tmp.png", dpi=80)
    plt.close(fig)
    os.replace(path + ".tmp.png", path)
