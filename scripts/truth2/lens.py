"""The camera: a pinhole with OpenCV's radial-tangential (radtan) lens, written here from its
definition, and the true camera of one run (the calibrated one moved by what a calibration
leaves). Camera frame: x right, y down, z along the optical axis; pixel centres at integer
coordinates, (0, 0) the centre of the top-left pixel."""
from dataclasses import dataclass, replace

import numpy as np

from . import frames

# What a target-board calibration of the camera leaves (1 sigma), the figures of the
# calibration report the filter is told (its consider parameters): focal length as a fraction,
# principal point in pixels, the boresight (the camera's rotation in the body) per axis, the
# lever arm per axis, the capture-time offset, and the distortion as a fraction of itself.
CALIBRATION_BUDGET = {
    "focal_sigma": 0.002,
    "principal_point_sigma_px": 0.5,
    "boresight_sigma_deg": 0.05,
    "lever_arm_sigma_m": 0.002,
    "time_offset_sigma_s": 0.001,
    "distortion_sigma": 0.05,
}


@dataclass(frozen=True)
class Lens:
    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int
    k1: float = 0.0
    k2: float = 0.0
    p1: float = 0.0
    p2: float = 0.0

    def distort(self, x, y):
        """Normalised undistorted (x, y) -> normalised distorted coordinates."""
        r2 = x * x + y * y
        radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
        xd = x * radial + 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x)
        yd = y * radial + self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y
        return xd, yd

    def undistort(self, xd, yd, iterations=20):
        """Inverse of distort by fixed-point iteration (converges for the mild lenses of
        narrow-field imagers: |k1| r^2 << 1; 20 steps leave < 1e-12 at the corners of the
        50-degree 320x256 camera with k1 = -0.08)."""
        x, y = np.array(xd, dtype=float), np.array(yd, dtype=float)
        for _ in range(iterations):
            r2 = x * x + y * y
            radial = 1.0 + self.k1 * r2 + self.k2 * r2 * r2
            dx = 2.0 * self.p1 * x * y + self.p2 * (r2 + 2.0 * x * x)
            dy = self.p1 * (r2 + 2.0 * y * y) + 2.0 * self.p2 * x * y
            x = (xd - dx) / radial
            y = (yd - dy) / radial
        return x, y

    def project(self, p_c):
        """Pixel (u, v) of camera-frame points (..., 3) with z > 0, through the lens."""
        p_c = np.asarray(p_c, dtype=float)
        xd, yd = self.distort(p_c[..., 0] / p_c[..., 2], p_c[..., 1] / p_c[..., 2])
        return np.stack([self.fx * xd + self.cx, self.fy * yd + self.cy], axis=-1)

    def rays(self, supersample):
        """Unit ray directions (H*n, W*n, 3) in the camera frame through the centres of an
        n x n grid of sub-pixels in every pixel (the image the lens forms on the detector)."""
        n = int(supersample)
        offsets = (np.arange(n) + 0.5) / n - 0.5
        u = (np.arange(self.width)[:, None] + offsets[None, :]).reshape(-1)
        v = (np.arange(self.height)[:, None] + offsets[None, :]).reshape(-1)
        uu, vv = np.meshgrid(u, v)
        x, y = self.undistort((uu - self.cx) / self.fx, (vv - self.cy) / self.fy)
        d = np.stack([x, y, np.ones_like(x)], axis=-1)
        return d / np.linalg.norm(d, axis=-1, keepdims=True)


@dataclass(frozen=True)
class TrueCamera:
    """The camera as it really is in one run: its lens and its mount in the wing body W
    (p_W = C_c_W p_c + p_c_W_m), and the offset of its capture time from the time stamp."""
    lens: Lens
    C_c_W: np.ndarray
    p_c_W_m: np.ndarray
    time_offset_s: float


def draw_true_camera(lens, C_c_W, p_c_W_m, rng, budget=CALIBRATION_BUDGET):
    """The calibrated camera moved by one draw of the calibration budget."""
    g = 1.0 + budget["focal_sigma"] * rng.standard_normal()
    d = 1.0 + budget["distortion_sigma"] * rng.standard_normal()
    pp = budget["principal_point_sigma_px"] * rng.standard_normal(2)
    true_lens = replace(lens, fx=lens.fx * g, fy=lens.fy * g, cx=lens.cx + pp[0],
                        cy=lens.cy + pp[1], k1=lens.k1 * d, k2=lens.k2 * d)
    boresight = np.deg2rad(budget["boresight_sigma_deg"]) * rng.standard_normal(3)
    return TrueCamera(
        lens=true_lens,
        C_c_W=np.asarray(C_c_W) @ frames.rotvec_to_dcm(boresight),
        p_c_W_m=np.asarray(p_c_W_m) + budget["lever_arm_sigma_m"] * rng.standard_normal(3),
        time_offset_s=budget["time_offset_sigma_s"] * rng.standard_normal())
