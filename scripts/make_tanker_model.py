#!/usr/bin/env python3
"""Generate the project's tanker models (assets/<name>.obj + .mtl + .yaml sidecar).

Made from published overall dimensions only (no third-party geometry), the layout between
them (chords, tail and engine positions) estimated from general-arrangement drawings:
  kc135r  KC-135R-like: length 41.53 m, span 39.88 m, height 12.70 m (ground to fin tip, gear
          down), wing quarter-chord sweep 35 deg, dihedral 7 deg, four CFM56 (F108) nacelles.
  kc46a   KC-46A-like (Boeing 767-2C): length 50.5 m, span 48.1 m, height 15.9 m, fuselage
          width 5.03 m, sweep 31.5 deg, dihedral 6 deg, two PW4062 nacelles.
Both: fin and tailplane, and the flying boom lowered 30 deg below the fuselage line (a
typical contact elevation).

File frame (a common airframe modelling convention): X aft (fuselage station), Y right
(butt line), Z up (water line), metres, origin at the nose tip on the fuselage centreline.
The sidecar maps it to the lead body frame (x forward, y right, z down).

Each part is an OBJ object with its own material; the sidecar gives every material an IR
temperature (engines and exhaust hot, airframe warm), and the formation data the simulator
takes from the tanker (its boom, the image search's rotation pivot). Run with Python 3 + numpy:
  python3 scripts/make_tanker_model.py [--airframe kc135r|kc46a] [output_dir]
  (default kc135r, into assets/ beside scripts/)
The output is deterministic; re-running it reproduces the committed files exactly.
"""
import math
import os
import sys

import numpy as np

# Every airframe-specific number (file frame: X aft, Y right, Z up, metres).
AIRFRAMES = {
    "kc135r": dict(
        title="KC-135R-like tanker",
        length_m=41.53, span_m=39.88, height_m=12.70, sweep_qc_deg=35.0, dihedral_deg=7.0,
        fuselage_radius_m=1.85,
        # Static ground line below the fuselage centreline with the gear down: the published
        # height is measured from it (the model itself flies gear up).
        ground_below_centreline_m=3.75,
        nose_length_m=6.5, barrel_end_m=29.0, tail_upsweep_m=1.3,
        wing_root_le=(13.6, 0.0, -1.0), wing_root_chord_m=8.9, wing_tip_chord_m=2.6,
        tailplane_root_le=(34.2, 0.0, 0.9), tailplane_chords_m=(4.3, 1.5), tailplane_semi_m=6.5,
        fin_root_le_x_m=33.0, fin_base_z_m=1.2, fin_chords_m=(6.8, 2.1), fin_sweep_deg=33.0,
        engines_y_m=(6.8, 12.0, -6.8, -12.0),
        nacelle_length_m=4.9, nacelle_radius_m=0.98, nacelle_drop_m=1.05,
        boom_hinge=(37.6, 0.0, 0.15), boom_length_m=11.8,
        # The formation geometry the shipped scenarios were built on (dynamics::
        # FormationGeometry's defaults), not this mesh's boom, whose hinge is 7.6 m further aft:
        # kept so that every figure measured on them stays comparable.
        formation_boom=((-30.0, 0.0, 1.8), 12.0, 30.0),
        rotation_pivot_L=(-20.0, 0.0, 0.0), wing_tip_deflection_m=0.8),
    "kc46a": dict(
        title="KC-46A-like tanker (767-2C)",
        length_m=50.5, span_m=48.1, height_m=15.9, sweep_qc_deg=31.5, dihedral_deg=6.0,
        fuselage_radius_m=2.515,
        ground_below_centreline_m=4.6,
        nose_length_m=7.5, barrel_end_m=36.5, tail_upsweep_m=1.7,
        wing_root_le=(17.5, 0.0, -1.2), wing_root_chord_m=10.4, wing_tip_chord_m=2.4,
        tailplane_root_le=(41.6, 0.0, 1.1), tailplane_chords_m=(5.6, 1.8), tailplane_semi_m=9.3,
        fin_root_le_x_m=39.0, fin_base_z_m=1.6, fin_chords_m=(8.2, 2.6), fin_sweep_deg=35.0,
        engines_y_m=(7.85, -7.85),
        nacelle_length_m=5.9, nacelle_radius_m=1.40, nacelle_drop_m=1.35,
        boom_hinge=(45.6, 0.0, 0.2), boom_length_m=13.8,
        # Its own boom: the hinge under the tail cone, lowered 30 deg, the nozzle at its end.
        formation_boom=((-45.6, 0.0, -0.2), 13.8, 30.0),
        rotation_pivot_L=None, wing_tip_deflection_m=1.0),
}
AF = AIRFRAMES["kc135r"]
LENGTH_M = SPAN_M = HEIGHT_M = SWEEP_QC_DEG = DIHEDRAL_DEG = FUSELAGE_RADIUS_M = None
GROUND_BELOW_CENTRELINE_M = WING_ROOT_LE = WING_ROOT_CHORD = WING_TIP_CHORD = None
BOOM_ELEVATION_DEG = 30.0


def configure(name):
    """Select an airframe: the module constants the part builders read."""
    global AF, LENGTH_M, SPAN_M, HEIGHT_M, SWEEP_QC_DEG, DIHEDRAL_DEG, FUSELAGE_RADIUS_M
    global GROUND_BELOW_CENTRELINE_M, WING_ROOT_LE, WING_ROOT_CHORD, WING_TIP_CHORD
    AF = AIRFRAMES[name]
    LENGTH_M, SPAN_M, HEIGHT_M = AF["length_m"], AF["span_m"], AF["height_m"]
    SWEEP_QC_DEG, DIHEDRAL_DEG = AF["sweep_qc_deg"], AF["dihedral_deg"]
    FUSELAGE_RADIUS_M = AF["fuselage_radius_m"]
    GROUND_BELOW_CENTRELINE_M = AF["ground_below_centreline_m"]
    WING_ROOT_LE = AF["wing_root_le"]
    WING_ROOT_CHORD, WING_TIP_CHORD = AF["wing_root_chord_m"], AF["wing_tip_chord_m"]

# Tessellation: about 5k triangles, so that facets stay under ~0.2 px at pre-contact range
# (fuselage 24-gon: 1.6 cm chord error) while the renderer's per-triangle cost stays low.
FUSELAGE_SIDES = 24

parts = []  # (name, material, vertices Nx3, triangles Mx3 0-based)


def add_part(name, material, verts, tris):
    parts.append((name, material, np.asarray(verts, float), np.asarray(tris, np.int64)))


def loft(rings, cap_start=False, cap_end=False, closed=False, orient=True):
    """Triangles joining consecutive closed rings (each M points); optional centroid caps;
    closed: the last ring joins the first (a revolved closed profile)."""
    rings = [np.asarray(r, float) for r in rings]
    m = len(rings[0])
    verts = list(np.concatenate(rings))
    tris = []
    n_r = len(rings)
    for i in range(n_r if closed else n_r - 1):
        a0, b0 = i * m, ((i + 1) % n_r) * m
        for j in range(m):
            j1 = (j + 1) % m
            tris.append((a0 + j, b0 + j, b0 + j1))
            tris.append((a0 + j, b0 + j1, a0 + j1))
    for cap, ring_index in ((cap_start, 0), (cap_end, n_r - 1)):
        if not cap:
            continue
        c = len(verts)
        verts.append(rings[ring_index].mean(axis=0))
        base = ring_index * m
        for j in range(m):
            tris.append((c, base + (j + 1) % m, base + j))
    if not orient:  # an open surface the caller closes
        return np.array(verts), np.array(tris)
    return orient_outward(np.array(verts), np.array(tris))


def orient_outward(v, t):
    """Wind every triangle counter-clockwise seen from outside (the renderer may then cull
    back faces): make neighbours agree across shared edges, then flip all if the enclosed
    volume comes out negative. The part must be closed: every edge shared by two triangles."""
    t = np.array(t)
    edges = {}
    for f, tri in enumerate(t):
        for k in range(3):
            a, b = int(tri[k]), int(tri[(k + 1) % 3])
            edges.setdefault((min(a, b), max(a, b)), []).append(f)
    bad = [e for e, fs in edges.items() if len(fs) != 2]
    if bad:
        raise ValueError(f"part not closed: {len(bad)} edges not shared by two triangles")
    done = np.zeros(len(t), bool)
    for seed in range(len(t)):
        if done[seed]:
            continue
        done[seed] = True
        stack = [seed]
        while stack:
            f = stack.pop()
            tri = t[f]
            for k in range(3):
                a, b = int(tri[k]), int(tri[(k + 1) % 3])
                for g in edges[(min(a, b), max(a, b))]:
                    if g == f or done[g]:
                        continue
                    # consistent neighbours traverse the shared edge in opposite directions
                    tg = list(t[g])
                    same = any(tg[i] == a and tg[(i + 1) % 3] == b for i in range(3))
                    if same:
                        t[g] = t[g][::-1]
                    done[g] = True
                    stack.append(g)
    p0, p1, p2 = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    volume = np.einsum("ij,ij->i", p0, np.cross(p1, p2)).sum() / 6.0
    if volume < 0:
        t = t[:, ::-1]
    return v, np.ascontiguousarray(t)


def circle(center, radius, n, axis="x"):
    t = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
    c = np.asarray(center, float)
    if axis == "x":
        return np.stack([np.full(n, c[0]), c[1] + radius * np.cos(t), c[2] + radius * np.sin(t)], 1)
    raise ValueError(axis)


def airfoil(thickness, n=10):
    """Closed symmetric NACA-00xx loop (x in 0..1 along chord, t normal), 2n-2 points."""
    beta = np.linspace(0.0, math.pi, n)
    x = 0.5 * (1.0 - np.cos(beta))
    yt = 5.0 * thickness * (0.2969 * np.sqrt(x) - 0.1260 * x - 0.3516 * x**2 + 0.2843 * x**3
                            - 0.1036 * x**4)
    upper = np.stack([x, yt], 1)
    lower = np.stack([x[::-1], -yt[::-1]], 1)[1:-1]
    return np.concatenate([upper, lower])


# ---- fuselage: ellipsoidal nose, constant barrel, upswept tail cone ------------------------
def fuselage():
    rings = []
    nose_len, barrel_end = AF["nose_length_m"], AF["barrel_end_m"]
    for s in np.linspace(0.0, 1.0, 9)[1:]:  # ellipsoidal nose
        x = nose_len * (1.0 - math.cos(0.5 * math.pi * s))
        r = FUSELAGE_RADIUS_M * math.sqrt(max(0.0, 1.0 - (1.0 - x / nose_len) ** 2))
        rings.append(circle((x, 0.0, 0.0), r, FUSELAGE_SIDES))
    for x in np.linspace(nose_len, barrel_end, 4)[1:]:
        rings.append(circle((x, 0.0, 0.0), FUSELAGE_RADIUS_M, FUSELAGE_SIDES))
    for s in np.linspace(0.0, 1.0, 10)[1:]:  # tail cone to the tail end at LENGTH_M
        x = barrel_end + s * (LENGTH_M - barrel_end)
        r = FUSELAGE_RADIUS_M * (1.0 - s) + 0.25 * s
        zc = AF["tail_upsweep_m"] * s**1.5  # upsweep: the underside rises toward the tail
        rings.append(circle((x, 0.0, zc), r, FUSELAGE_SIDES))
    v, t = loft(rings, cap_end=True, orient=False)
    # close the nose with a fan to the tip vertex, which is the origin
    tip = len(v)
    v = np.vstack([v, np.zeros((1, 3))])
    extra = [(tip, j, (j + 1) % FUSELAGE_SIDES) for j in range(FUSELAGE_SIDES)]
    return orient_outward(v, np.vstack([t, np.array(extra)]))


# ---- lifting surfaces -------------------------------------------------------------------
def lifting_surface(root_le, root_chord, tip_chord, semi_span, sweep_qc_deg, dihedral_deg,
                    t_root, t_tip, n_span, side, vertical=False):
    """Sections along the span; `side` = +1 right, -1 left; vertical: span along +Z."""
    rings = []
    tan_sweep = math.tan(math.radians(sweep_qc_deg))
    tan_dih = math.tan(math.radians(dihedral_deg))
    qc_root = root_le[0] + 0.25 * root_chord
    for s in np.linspace(0.0, 1.0, n_span):
        b = s * semi_span
        c = root_chord + (tip_chord - root_chord) * s
        th = t_root + (t_tip - t_root) * s
        le = qc_root + b * tan_sweep - 0.25 * c
        foil = airfoil(th)
        px = le + foil[:, 0] * c
        pt = foil[:, 1] * c
        if vertical:
            ring = np.stack([px, root_le[1] + pt, np.full_like(px, root_le[2] + b)], 1)
        else:
            ring = np.stack([px, np.full_like(px, root_le[1] + side * b),
                             root_le[2] + b * tan_dih + pt], 1)
        rings.append(ring)
    return loft(rings, cap_start=True, cap_end=True)


def wing_geometry(y):
    """Leading-edge X, chord and chord-plane Z of the wing at butt line |y|."""
    s = abs(y) / (0.5 * SPAN_M)
    c = WING_ROOT_CHORD + (WING_TIP_CHORD - WING_ROOT_CHORD) * s
    qc = WING_ROOT_LE[0] + 0.25 * WING_ROOT_CHORD + abs(y) * math.tan(math.radians(SWEEP_QC_DEG))
    z = WING_ROOT_LE[2] + abs(y) * math.tan(math.radians(DIHEDRAL_DEG))
    return qc - 0.25 * c, c, z


def revolve(profile, center_y, center_z, n=16, cap_start=False, cap_end=False, closed=False):
    rings = [circle((x, center_y, center_z), r, n) for x, r in profile]
    return loft(rings, cap_start=cap_start, cap_end=cap_end, closed=closed)


def nacelle(y):
    le, c, zw = wing_geometry(y)
    length = AF["nacelle_length_m"]
    x0 = le - 0.55 * length  # inlet ahead of the leading edge, exit under the wing
    zc = zw - 0.16 * c - AF["nacelle_drop_m"]
    r = AF["nacelle_radius_m"]
    outer = [(x0 + f * length, r * k) for f, k in
             ((0.0, 0.86), (0.06, 0.97), (0.45, 1.0), (1.0, 0.72))]
    # a cowl with a wall: out along the outside, back along the inside, closed
    inner = [(x, rk - 0.07) for x, rk in reversed(outer)]
    v, t = revolve(outer + inner, y, zc, closed=True)
    add_part(f"nacelle_{y:+.1f}", "nacelle", v, t)
    # recessed fan face (warm) closing the inlet: a thin closed disc
    fan = [(x0 + 0.25, 0.84 * r), (x0 + 0.35, 0.84 * r)]
    v, t = revolve(fan, y, zc, cap_start=True, cap_end=True)
    add_part(f"inlet_{y:+.1f}", "inlet", v, t)
    # core nozzle and plug: the hottest surfaces seen from behind
    x1 = x0 + length
    core = [(x1 - 0.3, 0.72 * r), (x1, 0.70 * r), (x1 + 0.6, 0.55 * r), (x1 + 1.3, 0.25),
            (x1 + 1.6, 0.05)]
    v, t = revolve(core, y, zc, cap_start=True, cap_end=True)
    add_part(f"exhaust_{y:+.1f}", "exhaust", v, t)
    # pylon: a thin slab from the nacelle crown to the wing's lower surface
    xa, xb = x0 + 0.6, x1 - 0.2
    half = 0.18
    zl, zu = zc + 0.8 * r, zw + 0.1
    rings = [np.array([[xa, y - half, zl], [xb, y - half, zl], [xb, y + half, zl],
                       [xa, y + half, zl]]),
             np.array([[xa + 0.8, y - half, zu], [xb, y - half, zu], [xb, y + half, zu],
                       [xa + 0.8, y + half, zu]])]
    v, t = loft(rings, cap_start=True, cap_end=True)
    add_part(f"pylon_{y:+.1f}", "pylon", v, t)


def boom():
    hinge = np.array(AF["boom_hinge"])
    k = AF["boom_length_m"] / 11.8  # the profile below is drawn for an 11.8 m boom
    el = math.radians(BOOM_ELEVATION_DEG)
    d = np.array([math.cos(el), 0.0, -math.sin(el)])
    # orthonormal frame around the boom axis
    e1 = np.array([0.0, 1.0, 0.0])
    e2 = np.cross(d, e1)
    n = 16
    ang = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)

    def ring(dist, r):
        c = hinge + dist * d
        return c + r * (np.outer(np.cos(ang), e1) + np.outer(np.sin(ang), e2))

    profile = [(0.0, 0.32), (0.6, 0.36), (8.0, 0.33), (8.3, 0.20), (11.0, 0.17), (11.4, 0.22),
               (11.8, 0.10)]
    v, t = loft([ring(s * k, r) for s, r in profile], cap_start=True, cap_end=True)
    add_part("boom_tube", "boom", v, t)
    # ruddevators: a V of two small surfaces near the aft end of the fixed tube
    for side in (-1, 1):
        root = hinge + 6.4 * k * d
        rings = []
        for s in np.linspace(0.0, 1.0, 4):
            b = 0.3 + 2.0 * s
            c = 1.4 - 0.6 * s
            foil = airfoil(0.10)
            along = (foil[:, 0] - 0.5) * c + 0.5 * s
            out = b * np.array([0.0, side * math.cos(math.radians(30)),
                                -math.sin(math.radians(30))])
            normal = np.array([0.0, -side * math.sin(math.radians(30)),
                               -math.cos(math.radians(30))])
            pts = root + np.outer(along, d) + out + np.outer(foil[:, 1] * c, normal)
            rings.append(pts)
        v, t = loft(rings, cap_start=True, cap_end=True)
        add_part(f"ruddevator_{side:+d}", "boom", v, t)


def build():
    v, t = fuselage()
    add_part("fuselage", "fuselage", v, t)
    semi = 0.5 * SPAN_M
    for side in (1, -1):
        v, t = lifting_surface(WING_ROOT_LE, WING_ROOT_CHORD, WING_TIP_CHORD, semi,
                               SWEEP_QC_DEG, DIHEDRAL_DEG, 0.13, 0.09, 8, side)
        add_part(f"wing_{'right' if side > 0 else 'left'}", "wing", v, t)
        v, t = lifting_surface(AF["tailplane_root_le"], *AF["tailplane_chords_m"],
                               AF["tailplane_semi_m"], SWEEP_QC_DEG, DIHEDRAL_DEG,
                               0.11, 0.09, 4, side)
        add_part(f"tailplane_{'right' if side > 0 else 'left'}", "tail", v, t)
    fin_base_z = AF["fin_base_z_m"]
    fin_tip_z = HEIGHT_M - GROUND_BELOW_CENTRELINE_M
    v, t = lifting_surface((AF["fin_root_le_x_m"], 0.0, fin_base_z), *AF["fin_chords_m"],
                           fin_tip_z - fin_base_z, AF["fin_sweep_deg"],
                           0.0, 0.11, 0.09, 5, 1, vertical=True)
    add_part("fin", "tail", v, t)
    for y in AF["engines_y_m"]:
        nacelle(y)
    boom()


MATERIALS = {  # name: (diffuse colour for viewers, IR temperature 0..1 for the sidecar)
    "fuselage": ((0.75, 0.75, 0.75), 0.55),
    "wing": ((0.70, 0.70, 0.72), 0.50),
    "tail": ((0.70, 0.70, 0.72), 0.50),
    "nacelle": ((0.60, 0.60, 0.62), 0.72),
    "pylon": ((0.65, 0.65, 0.65), 0.65),
    "inlet": ((0.30, 0.30, 0.30), 0.60),
    "exhaust": ((0.25, 0.20, 0.20), 1.00),
    "boom": ((0.80, 0.80, 0.80), 0.45),
}


def write(out_dir, stem):
    os.makedirs(out_dir, exist_ok=True)
    title = AF["title"]
    with open(os.path.join(out_dir, f"{stem}.mtl"), "w") as f:
        f.write(f"# {title}, generated by scripts/make_tanker_model.py\n")
        for name, (kd, _) in MATERIALS.items():
            f.write(f"newmtl {name}\nKd {kd[0]:.2f} {kd[1]:.2f} {kd[2]:.2f}\n\n")
    n_tris = 0
    with open(os.path.join(out_dir, f"{stem}.obj"), "w") as f:
        f.write(f"# {title}, generated by scripts/make_tanker_model.py from published\n"
                "# dimensions. Axes: X aft, Y right, Z up; metres; origin = nose tip on the\n"
                f"# fuselage centreline (see {stem}.yaml for the lead-body-frame mapping).\n")
        f.write(f"mtllib {stem}.mtl\n")
        base = 1
        for name, mat, v, t in parts:
            f.write(f"o {name}\nusemtl {mat}\n")
            for p in v:
                f.write(f"v {p[0]:.4f} {p[1]:.4f} {p[2]:.4f}\n")
            for tri in t:
                f.write(f"f {tri[0] + base} {tri[1] + base} {tri[2] + base}\n")
            base += len(v)
            n_tris += len(t)
    with open(os.path.join(out_dir, f"{stem}.yaml"), "w") as f:
        f.write(f"# Sidecar of {stem}.obj (generated by scripts/make_tanker_model.py).\n"
                "# Maps the file's axes, units and origin to the lead body frame\n"
                "# (x forward, y right, z down, metres) and gives IR temperatures.\n")
        f.write(f"model: {stem}.obj\n")
        f.write("metres_per_unit: 1.0\n")
        f.write("# lead axis = signed file axis: x_L = -X (file X points aft), y_L = Y, z_L = -Z\n")
        f.write("axes_L: \"-x y -z\"\n")
        f.write("origin_file: [0.0, 0.0, 0.0]\n")
        f.write("reference_point: fuselage nose tip on the centreline\n")
        f.write("# every part closed and wound counter-clockwise seen from outside\n")
        f.write("closed_outward: true\n")
        f.write("# the wings' 1-g in-flight bend at the tips (the file holds the jig shape)\n")
        f.write(f"wing_tip_deflection_m: {AF['wing_tip_deflection_m']}\n")
        f.write("# parts that move on the real tanker: the image update leaves them out of its fit\n")
        f.write("articulated: [boom, ruddevator]\n")
        pivot, length, elevation = AF["formation_boom"]
        if stem == "kc135r":
            f.write("# the formation's boom (dynamics/formation.hpp): the geometry the shipped\n"
                    "# scenarios were built on, 7.6 m ahead of this mesh's boom hinge (kept so\n"
                    "# that their figures stay comparable)\n")
        else:
            f.write("# the formation's boom (dynamics/formation.hpp): this mesh's own\n")
        f.write(f"boom_pivot_L_m: [{pivot[0]:.1f}, {pivot[1]:.1f}, {pivot[2]:.1f}]\n")
        f.write(f"boom_length_m: {length:.1f}\n")
        f.write(f"boom_elevation_deg: {elevation:.0f}\n")
        if AF["rotation_pivot_L"] is not None:
            q = AF["rotation_pivot_L"]
            f.write("# the image search's rotation pivot: mid-fuselage\n")
            f.write(f"rotation_pivot_L_m: [{q[0]:.1f}, {q[1]:.1f}, {q[2]:.1f}]\n")
        f.write("temperature:\n  default: 0.5\n  materials:\n")
        for name, (_, temp) in MATERIALS.items():
            f.write(f"    {name}: {temp:.2f}\n")
    return n_tris


def main():
    here = os.path.dirname(os.path.abspath(__file__))
    args = sys.argv[1:]
    name = "kc135r"
    if len(args) >= 2 and args[0] == "--airframe":
        name = args[1]
        args = args[2:]
    if name not in AIRFRAMES:
        sys.exit(f"make_tanker_model.py: --airframe must be one of {', '.join(AIRFRAMES)}")
    configure(name)
    out_dir = args[0] if args else os.path.join(here, "..", "assets")
    build()
    allv = np.concatenate([v for _, m, v, _ in parts if m != "boom"])
    lo, hi = allv.min(axis=0), allv.max(axis=0)
    n = write(out_dir, name)
    print(f"{n} triangles; airframe (no boom) extent X {hi[0] - lo[0]:.2f} m, "
          f"Y {hi[1] - lo[1]:.2f} m, fin tip to ground {hi[2] + GROUND_BELOW_CENTRELINE_M:.2f} m")


if __name__ == "__main__":
    main()
