"""The detector behind the lens: optics blur, pixel-area integration of the supersampled
radiance, an uncooled microbolometer's noise and residual fixed pattern after its
non-uniformity correction, and an automatic gain control into 8 bits."""
import numpy as np

from . import emission

# An uncooled 320x256 LWIR core (17 um pitch, f/1.0) after its factory non-uniformity
# correction: the optics' blur (diffraction at 10 um is sigma ~0.25 px; defocus and
# aberrations bring the spot to ~0.6 px), NETD 50 mK, residual fixed pattern 1% in gain and
# 0.1 K in offset, a few dead pixels; the AGC maps the 1st..98th radiance percentiles of a
# frame to counts 12..243, smoothed over 2 s, as imager AGCs do.
DETECTOR = {
    "blur_sigma_px": 0.6,
    "netd_k": 0.05,
    "fixed_gain_sigma": 0.01,
    "fixed_offset_k": 0.1,
    "dead_pixels": 4,
    "agc_percentiles": (1.0, 98.0),
    "agc_counts": (12.0, 243.0),
    "agc_tau_s": 2.0,
}


def gaussian_blur(image, sigma_px):
    """Separable Gaussian blur (edges extended), kernel out to 3 sigma."""
    if sigma_px <= 0:
        return image
    r = max(1, int(np.ceil(3 * sigma_px)))
    k = np.exp(-0.5 * (np.arange(-r, r + 1) / sigma_px) ** 2)
    k /= k.sum()
    out = np.pad(image, ((r, r), (0, 0)), mode="edge")
    out = sum(k[i] * out[i:i + image.shape[0]] for i in range(2 * r + 1))
    out = np.pad(out, ((0, 0), (r, r)), mode="edge")
    return sum(k[i] * out[:, i:i + image.shape[1]] for i in range(2 * r + 1))


def area_integrate(image, n):
    """The mean over each pixel's n x n sub-pixels."""
    h, w = image.shape[0] // n, image.shape[1] // n
    return image.reshape(h, n, w, n).mean(axis=(1, 3))


class Detector:
    """One run's detector: its fixed pattern drawn once, its AGC state carried over frames."""

    def __init__(self, width, height, rng, scene_k=255.0, config=DETECTOR):
        self.c = config
        self.rng = rng
        # radiance per kelvin at the scene's temperature: NETD and offsets in radiance
        dL_dT = (emission.band_radiance(scene_k + 0.5) - emission.band_radiance(scene_k - 0.5))
        self.noise_L = config["netd_k"] * dL_dT
        self.gain = 1.0 + config["fixed_gain_sigma"] * rng.standard_normal((height, width))
        self.offset = config["fixed_offset_k"] * dL_dT * rng.standard_normal((height, width))
        n = config["dead_pixels"]
        self.dead = (rng.integers(0, height, n), rng.integers(0, width, n), rng.integers(0, 2, n))
        self.agc = None
        self.t_s = None

    def frame(self, radiance_sub, supersample, t_s):
        """8-bit frame of a supersampled radiance image."""
        L = gaussian_blur(radiance_sub, self.c["blur_sigma_px"] * supersample)
        L = area_integrate(L, supersample)
        s = self.gain * L + self.offset + self.noise_L * self.rng.standard_normal(L.shape)
        lo, hi = np.percentile(s, self.c["agc_percentiles"])
        if self.agc is None:
            self.agc = np.array([lo, hi])
        else:
            a = np.exp(-max(t_s - self.t_s, 0.0) / self.c["agc_tau_s"])
            self.agc = a * self.agc + (1 - a) * np.array([lo, hi])
        self.t_s = t_s
        c0, c1 = self.c["agc_counts"]
        counts = c0 + (s - self.agc[0]) / max(self.agc[1] - self.agc[0], 1e-12) * (c1 - c0)
        counts[self.dead[0], self.dead[1]] = np.where(self.dead[2] == 1, 255.0, 0.0)
        return np.clip(np.rint(counts), 0, 255).astype(np.uint8)
