"""What an approach is scored on: the boom envelope and the separation of the airframes."""
import math

import numpy as np


def distance_to_box(points, lo, hi):
    """Euclidean distance of each point (N, 3) to the axis-aligned box [lo, hi] (0 inside)."""
    d = np.maximum(np.maximum(lo - points, 0.0), points - hi)
    return np.sqrt(np.einsum("ij,ij->i", d, d))


def sample_triangles(triangles, spacing_m):
    """Points on every triangle (N, 3, 3) on a barycentric grid whose steps along both edges
    from the first vertex are at most spacing_m: every point of a triangle lies within
    spacing_m of a sample (half a cell's diagonal is less than its longest edge), so the
    separation measured from them is at most spacing_m above the true one."""
    out = []
    for a, b, c in triangles:
        n = max(1, int(math.ceil(max(np.linalg.norm(b - a), np.linalg.norm(c - a),
                                     np.linalg.norm(c - b)) / spacing_m)))
        i, j = np.meshgrid(np.arange(n + 1), np.arange(n + 1), indexing="ij")
        keep = (i + j) <= n
        u, v = i[keep] / n, j[keep] / n
        out.append(a + np.outer(u, b - a) + np.outer(v, c - a))
    return np.concatenate(out) if out else np.zeros((0, 3))


class Separation:
    """Minimum distance between the receiver's box (in its body frame W) and the tanker's
    surface (sampled points in L)."""

    def __init__(self, tanker_points_L, box_lo_W, box_hi_W):
        self.points_L = np.asarray(tanker_points_L, dtype=float)
        self.lo = np.asarray(box_lo_W, dtype=float)
        self.hi = np.asarray(box_hi_W, dtype=float)

    def __call__(self, r_W_L, C_W_L):
        """r_W_L: the receiver's body origin in L; C_W_L: its attitude (W -> L)."""
        points_W = (self.points_L - r_W_L) @ C_W_L  # rows: C_W_L^T (x_L - r)
        return float(distance_to_box(points_W, self.lo, self.hi).min())


def in_envelope(receptacle_L, contact_L, radius_m):
    return float(np.linalg.norm(np.asarray(receptacle_L) - contact_L)) <= radius_m


def longest_run_s(flags, dt_s):
    """Longest stretch of consecutive True samples, in seconds."""
    best = cur = 0
    for f in flags:
        cur = cur + 1 if f else 0
        best = max(best, cur)
    return best * dt_s


def exits(flags):
    """Indices where a stretch of True ends (an exit from the envelope)."""
    return [k for k in range(1, len(flags)) if flags[k - 1] and not flags[k]]
