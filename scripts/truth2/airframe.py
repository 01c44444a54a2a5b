"""The tanker: its mesh in the lead body frame L (x forward, y right, z down; origin the nose
tip) and how the real airframe of one run differs from it. Only the mesh file and its
sidecar's axes, units, origin and 1-g wing bend are read; the parts are the mesh's materials."""
from dataclasses import dataclass
import os

import numpy as np
import trimesh
import yaml

# How the real tanker differs from its model (1 sigma), from physics, not from any fit:
# - scale: published dimensions hold a 41.5 m airframe to about 0.1 m (0.3%);
# - the wings' tip deflection moves with the fuel load: the 1-g bend scales with the wing
#   root bending moment, which the fuel in the wings changes by about a quarter over a
#   refuelling (25% of the sidecar's 1-g bend per run), and gusts flex it (the first bending
#   mode of a 40 m wing is near 1.5 Hz: 5 cm, correlated over 1.5 s);
# - the boom operator holds the boom within a few degrees of its trail position (3 deg in
#   elevation and azimuth, over 4 s).
AIRFRAME_BUDGET = {
    "scale_sigma": 0.003,
    "wing_bend_fraction_sigma": 0.25,
    "wing_flex_sigma_m": 0.05,
    "wing_flex_tau_s": 1.5,
    "boom_sigma_deg": 3.0,
    "boom_tau_s": 4.0,
}

BENDING_PARTS = ("wing", "nacelle", "pylon", "inlet", "exhaust")


def _axes_matrix(text):
    """The sidecar's axes_L ("-x y -z": x_L = -X, y_L = Y, z_L = -Z) as a 3x3 matrix."""
    tokens = text.split()
    if len(tokens) != 3:
        raise ValueError(f"axes_L must name three signed axes, got '{text}'")
    A = np.zeros((3, 3))
    for row, tok in enumerate(tokens):
        sign = -1.0 if tok.startswith("-") else 1.0
        axis = "xyz".index(tok.lstrip("+-").lower())
        A[row, axis] = sign
    if abs(abs(np.linalg.det(A)) - 1.0) > 1e-9:
        raise ValueError(f"axes_L '{text}' is not a permutation of the axes")
    return A


def _face_components(faces, vertex_count):
    """Connected pieces of a mesh (faces sharing a vertex), labelled 0..k-1 per face."""
    parent = np.arange(vertex_count)

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    for a, b, c in faces:
        ra, rb, rc = find(a), find(b), find(c)
        parent[rb] = ra
        parent[rc] = ra
    roots = np.array([find(f[0]) for f in faces])
    return np.unique(roots, return_inverse=True)[1]


@dataclass
class Airframe:
    vertices_L: np.ndarray   # (V, 3) the jig shape in L, metres
    faces: np.ndarray        # (F, 3)
    face_part: np.ndarray    # (F,) index into parts
    parts: list              # part names: the materials, the boom split into tube and rest
    wing_tip_deflection_m: float  # the model's 1-g bend at the tips (the sidecar's)
    wing_root_y_m: float     # half-width of the fuselage: the bend starts there
    wing_tip_y_m: float
    boom_hinge_L_m: np.ndarray

    def vertex_part(self):
        vp = np.full(len(self.vertices_L), -1)
        vp[self.faces.reshape(-1)] = np.repeat(self.face_part, 3)
        return vp


def load_airframe(sidecar_path):
    with open(sidecar_path) as f:
        side = yaml.safe_load(f)
    mesh_path = os.path.join(os.path.dirname(sidecar_path), side["model"])
    A = _axes_matrix(side.get("axes_L", "x y z"))
    scale = float(side.get("metres_per_unit", 1.0))
    origin = np.asarray(side.get("origin_file", [0.0, 0.0, 0.0]), dtype=float)
    scene = trimesh.load(mesh_path, force="scene", group_material=True, process=False)
    vertices, faces, face_part, parts = [], [], [], []
    base = 0
    for name, geom in scene.geometry.items():
        material = getattr(geom.visual, "material", None)
        part = (material.name if material is not None and material.name else name).lower()
        v = (np.asarray(geom.vertices, dtype=float) - origin) * scale @ A.T
        pieces = [(part, np.asarray(geom.faces))]
        if part == "boom":  # the tube is the long piece; the rest (ruddevators) stays put
            gf = np.asarray(geom.faces)
            labels = _face_components(gf, len(v))
            ext = [np.ptp(v[gf[labels == k].reshape(-1), 0]) for k in range(labels.max() + 1)]
            tube = int(np.argmax(ext))
            pieces = [("boom", np.asarray(geom.faces)[labels == tube]),
                      ("ruddevator", np.asarray(geom.faces)[labels != tube])]
        vertices.append(v)
        for pname, f in pieces:
            if len(f) == 0:
                continue
            if pname not in parts:
                parts.append(pname)
            faces.append(f + base)
            face_part.append(np.full(len(f), parts.index(pname)))
        base += len(v)
    V = np.concatenate(vertices)
    F = np.concatenate(faces)
    P = np.concatenate(face_part)
    fus = [i for i, p in enumerate(parts) if p == "fuselage"]
    fus_v = F[np.isin(P, fus)].reshape(-1)
    root_y = float(np.max(np.abs(V[fus_v, 1]))) if len(fus_v) else 0.0
    tip_y = float(np.max(np.abs(V[:, 1])))
    hinge = np.zeros(3)
    if "boom" in parts:
        tube_v = np.unique(F[P == parts.index("boom")].reshape(-1))
        front = tube_v[V[tube_v, 0] > V[tube_v, 0].max() - 0.2]
        hinge = V[front].mean(axis=0)
    return Airframe(V, F, P, parts, float(side.get("wing_tip_deflection_m", 0.0)), root_y, tip_y,
                    hinge)


class GaussMarkov:
    """A first-order Gauss-Markov process sampled at arbitrary increasing times (exact)."""

    def __init__(self, sigma, tau_s, rng, size=1):
        self.sigma, self.tau_s, self.rng = sigma, tau_s, rng
        self.value = sigma * rng.standard_normal(size)
        self.t_s = None

    def at(self, t_s):
        if self.t_s is not None:
            a = np.exp(-max(t_s - self.t_s, 0.0) / self.tau_s)
            self.value = a * self.value + self.sigma * np.sqrt(1 - a * a) * \
                self.rng.standard_normal(self.value.shape)
        self.t_s = t_s
        return self.value


class RealAirframe:
    """The airframe of one run: its scale and wing bend drawn once, its flex and boom over
    time. shape(t) gives the vertices the camera sees at t."""

    def __init__(self, airframe, rng, budget=AIRFRAME_BUDGET):
        self.a = airframe
        self.scale = 1.0 + budget["scale_sigma"] * rng.standard_normal()
        self.tip_deflection_m = airframe.wing_tip_deflection_m * (
            1.0 + budget["wing_bend_fraction_sigma"] * rng.standard_normal())
        self.flex = GaussMarkov(budget["wing_flex_sigma_m"], budget["wing_flex_tau_s"], rng)
        self.boom = GaussMarkov(np.deg2rad(budget["boom_sigma_deg"]), budget["boom_tau_s"], rng, 2)
        vp = airframe.vertex_part()
        bend_ids = [i for i, p in enumerate(airframe.parts) if p in BENDING_PARTS]
        span = (np.abs(airframe.vertices_L[:, 1]) - airframe.wing_root_y_m) / max(
            airframe.wing_tip_y_m - airframe.wing_root_y_m, 1e-9)
        # the bend's shape: a cantilever under a distributed load, close to quadratic in span
        self.bend_weight = np.where(np.isin(vp, bend_ids) & (span > 0), np.clip(span, 0, 1) ** 2,
                                    0.0)
        self.boom_vertices = vp == (airframe.parts.index("boom") if "boom" in airframe.parts
                                    else -2)

    def shape(self, t_s):
        V = self.a.vertices_L.copy()
        tip = self.tip_deflection_m + float(self.flex.at(t_s)[0])
        V[:, 2] -= tip * self.bend_weight  # up is -z
        elevation, azimuth = self.boom.at(t_s)
        if self.boom_vertices.any():
            # about the hinge: pitch (about y) then yaw (about z)
            ce, se, ca, sa = np.cos(elevation), np.sin(elevation), np.cos(azimuth), np.sin(azimuth)
            R = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]]) @ np.array(
                [[ce, 0, se], [0, 1, 0], [-se, 0, ce]])
            h = self.a.boom_hinge_L_m
            V[self.boom_vertices] = (V[self.boom_vertices] - h) @ R.T + h
        return V * self.scale  # about the nose tip, the origin of L
