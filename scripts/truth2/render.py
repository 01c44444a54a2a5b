"""One run's frames: the rays of the true camera traced with Embree through the real
airframe of the run, shaded with the emission model, and read out by the detector."""
import numpy as np
import trimesh
from trimesh.ray.ray_pyembree import RayMeshIntersector

from . import airframe as airframe_mod
from . import emission, frames
from .detector import Detector, area_integrate
from .lens import CALIBRATION_BUDGET, draw_true_camera


class RunRenderer:
    """Every draw of one run from one seed (the true camera, the airframe, the temperatures,
    the sky, the detector), then frame(t_s) for each time stamp in order."""

    def __init__(self, airframe, lens, C_c_W, p_c_W_m, truth, seed, supersample=2,
                 calibration_budget=CALIBRATION_BUDGET):
        rng = np.random.default_rng(seed)
        self.truth = truth
        self.n = int(supersample)
        self.camera = draw_true_camera(lens, C_c_W, p_c_W_m, rng, calibration_budget)
        self.real = airframe_mod.RealAirframe(airframe, rng)
        self.faces = airframe.faces
        self.face_part = airframe.face_part
        p_W, _, _, _ = truth.at(truth.t_ns[0] * 1e-9)
        lat, lon, alt = frames.ecef_to_lat_lon_alt(p_W)
        self.origin_e, self.C_e_n0 = p_W, frames.C_e_n(lat, lon)
        speed = float(np.linalg.norm(truth.lead[0, 7:10]))
        self.ambient_k = emission.isa_temperature_k(alt)
        self.skin_k = emission.recovery_temperature_k(self.ambient_k, speed)
        self.part_k = emission.draw_part_temperatures(airframe.parts, self.skin_k, rng)
        self.part_eps = emission.emissivity_of(airframe.parts)
        el, az = np.deg2rad(rng.uniform(15.0, 75.0)), rng.uniform(0.0, 2 * np.pi)
        self.sun_n = np.array([np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), -np.sin(el)])
        self.sky = emission.Sky(alt, rng)
        self.detector = Detector(lens.width, lens.height, rng, scene_k=self.skin_k)
        self.rays_c = self.camera.lens.rays(self.n).reshape(-1, 3)
        self.shape_hw = (lens.height * self.n, lens.width * self.n)
        self.draws = {
            "seed": int(seed), "supersample": self.n,
            "focal_scale": self.camera.lens.fx / lens.fx,
            "principal_point_px": [self.camera.lens.cx, self.camera.lens.cy],
            "distortion_k1_k2": [self.camera.lens.k1, self.camera.lens.k2],
            "C_c_W_true": self.camera.C_c_W.tolist(),
            "lever_arm_error_m": (self.camera.p_c_W_m - np.asarray(p_c_W_m)).tolist(),
            "time_offset_s": self.camera.time_offset_s,
            "scale": self.real.scale, "wing_tip_deflection_m": self.real.tip_deflection_m,
            "ambient_k": self.ambient_k, "skin_k": self.skin_k,
            "part_k": dict(zip(airframe.parts, self.part_k.round(2).tolist())),
            "sun_elevation_deg": float(np.rad2deg(el)),
            "cloud_deck_m": self.sky.deck_m, "cloud_cover": self.sky.cover,
        }

    def geometry(self, t_s):
        """The true camera at its capture time: its position in L, C_c_L and C_c_n, the lead's
        C_L_n, and its NED position from the run's first point."""
        p_W, C_W_e, p_L, C_L_e = self.truth.at(t_s + self.camera.time_offset_s)
        p_cam_e = p_W + C_W_e @ self.camera.p_c_W_m
        C_c_e = C_W_e @ self.camera.C_c_W
        lat, lon, _ = frames.ecef_to_lat_lon_alt(p_W)
        C_e_n = frames.C_e_n(lat, lon)
        return (C_L_e.T @ (p_cam_e - p_L), C_L_e.T @ C_c_e, C_e_n @ C_c_e, C_e_n @ C_L_e,
                self.C_e_n0 @ (p_cam_e - self.origin_e))

    def radiance(self, t_s):
        """The supersampled in-band radiance image (H n, W n) at t_s."""
        p_cam_L, C_c_L, C_c_n, C_L_n, p_n = self.geometry(t_s)
        mesh = trimesh.Trimesh(self.real.shape(t_s), self.faces, process=False)
        d_L = frames.rotate(C_c_L, self.rays_c)
        origins = np.broadcast_to(p_cam_L, d_L.shape)
        tri = RayMeshIntersector(mesh).intersects_first(origins, d_L)
        hit = tri >= 0
        L = np.empty(len(tri))
        miss = ~hit
        L[miss] = self.sky.radiance(frames.rotate(C_c_n, self.rays_c[miss]), p_n, t_s)
        if hit.any():
            f = tri[hit]
            part = self.face_part[f]
            n_L = mesh.face_normals[f]
            n_n = frames.rotate(C_L_n, n_L)
            T = self.part_k[part] + emission.SUN_HEATING_K * np.clip(np.einsum("ij,j->i", n_n, self.sun_n), 0, 1)
            eps = self.part_eps[part]
            d = d_L[hit]
            r_L = d - 2 * np.sum(d * n_L, axis=1, keepdims=True) * n_L
            # the reflected sky without its clouds: 5-20% of the radiance, smooth over a face
            L_refl = self.sky.radiance(frames.rotate(C_L_n, r_L), p_n, t_s, clouds=False)
            L[hit] = eps * emission.band_radiance(T) + (1 - eps) * L_refl
        # the fraction of each pixel the tanker covers (for the tests' silhouettes)
        self.coverage = area_integrate(hit.reshape(self.shape_hw).astype(float), self.n)
        return L.reshape(self.shape_hw)

    def frame(self, t_s):
        return self.detector.frame(self.radiance(t_s), self.n, t_s)
