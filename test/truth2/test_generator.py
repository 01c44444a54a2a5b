"""The airframe, the emission model, the detector, and the generator against prenav's own
recorded datasets (their truth, their frames)."""
import csv
import os
import subprocess
import sys

import numpy as np
import pytest
from PIL import Image

from conftest import ROOT
from truth2 import airframe, dataset, emission
from truth2.detector import Detector, gaussian_blur
from truth2.render import RunRenderer

SIDECAR = os.path.join(ROOT, "assets", "kc135r.yaml")
RENDER = os.path.join(ROOT, "scripts", "truth2-render.py")
ZERO_CALIBRATION = {k: 0.0 for k in ("focal_sigma", "principal_point_sigma_px",
                                     "boresight_sigma_deg", "lever_arm_sigma_m",
                                     "time_offset_sigma_s", "distortion_sigma")}


@pytest.fixture(scope="module")
def tanker():
    return airframe.load_airframe(SIDECAR)


def test_the_mesh_comes_into_the_lead_frame_with_its_parts(tanker):
    # assets/kc135r.yaml: x_L = -X, z_L = -Z; the nose tip at the origin; the fuselage 41.53 m
    # long, the span 39.88 m (README "Tanker models"; the boom reaches aft of the fuselage)
    V = tanker.vertices_L
    fus = np.unique(tanker.faces[tanker.face_part == tanker.parts.index("fuselage")])
    assert abs(V[:, 0].max()) < 1e-9 and abs(V[fus, 0].min() + 41.53) < 0.01
    assert abs(np.ptp(V[:, 1]) - 39.88) < 0.01
    for part in ("fuselage", "wing", "tail", "nacelle", "exhaust", "boom", "ruddevator"):
        assert part in tanker.parts
    # the boom tube is the long piece of the boom material, hinged at its forward end
    tube = np.unique(tanker.faces[tanker.face_part == tanker.parts.index("boom")])
    assert np.ptp(V[tube, 0]) > 5.0 and tanker.boom_hinge_L_m[0] > V[tube, 0].min() + 5.0


def test_the_wing_bends_up_by_the_drawn_tip_deflection_and_nothing_else_moves(tanker):
    budget = dict(airframe.AIRFRAME_BUDGET, scale_sigma=0.0, wing_flex_sigma_m=0.0,
                  boom_sigma_deg=0.0)
    real = airframe.RealAirframe(tanker, np.random.default_rng(4), budget)
    dz = real.shape(0.0)[:, 2] - tanker.vertices_L[:, 2]
    vp = tanker.vertex_part()
    wing = vp == tanker.parts.index("wing")
    tip = wing & (np.abs(tanker.vertices_L[:, 1]) > tanker.wing_tip_y_m - 1e-6)
    assert np.allclose(dz[tip], -real.tip_deflection_m, atol=1e-12)  # up is -z
    fixed = np.isin(vp, [tanker.parts.index(p) for p in ("fuselage", "tail", "boom")])
    assert np.max(np.abs(dz[fixed])) < 1e-12  # the boom turned by 0 about its hinge: rounding
    assert real.tip_deflection_m != tanker.wing_tip_deflection_m  # drawn, not the model's


def test_band_radiance_grows_with_temperature_as_planck_says():
    # at 10 um, c2 / (lambda T) = 5.62 at 256 K and 2.40 at 600 K: Planck's ratio is
    # (e^5.62 - 1) / (e^2.40 - 1) = 27.5; over 8-12 um the band ratio lies within 25..35
    ratio = emission.band_radiance(600.0) / emission.band_radiance(256.0)
    exact = emission._band_radiance_exact(600.0)[0] / emission._band_radiance_exact(256.0)[0]
    assert 25 < ratio < 35 and abs(ratio / exact - 1) < 1e-3  # the 0.5 K table interpolates
    assert np.all(np.diff(emission.band_radiance(np.linspace(150, 900, 200))) > 0)


def test_recovery_temperature_of_the_flight_condition():
    # 7620 m: ISA 238.6 K; 200 m/s: + 0.89 * 200^2 / 2010 = 17.7 K
    t = emission.isa_temperature_k(7620.0)
    assert abs(t - 238.62) < 0.01
    assert abs(emission.recovery_temperature_k(t, 200.0) - (t + 17.71)) < 0.01


def test_the_sky_is_darker_overhead_than_at_the_horizon():
    sky = emission.Sky(7620.0, np.random.default_rng(5))
    el = np.deg2rad([80.0, 30.0, 5.0])
    d = np.stack([np.cos(el), 0 * el, -np.sin(el)], axis=-1)
    L = sky.radiance(d, np.zeros(3), 0.0, clouds=False)
    assert L[0] < L[1] < L[2]


def test_blur_keeps_the_mean_and_the_agc_spreads_into_8_bits():
    rng = np.random.default_rng(6)
    img = rng.random((64, 80))
    assert abs(gaussian_blur(img, 1.2).mean() - img.mean()) < 0.01  # edges extended: ~1e-3
    det = Detector(40, 32, rng)
    scene = np.full((64, 80), emission.band_radiance(230.0))
    scene[16:48, 20:60] = emission.band_radiance(256.0)
    out = det.frame(scene, 2, 0.0)
    assert out.dtype == np.uint8 and out.shape == (32, 40)
    # the AGC's 1st..98th percentiles of the signal go to counts 12..243 (quantised: +-1; the
    # 4 dead pixels of 1280 move neither percentile by more than a count)
    assert abs(np.percentile(out, 1) - 12) <= 2 and abs(np.percentile(out, 98) - 243) <= 2
    # the warmer target well above the sky (26 K of contrast, the sky's spread ~4 counts)
    assert np.median(out[12:20, 15:25]) - np.median(out[:6]) > 150


def _run_csv(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("# ")))


def test_the_truth_read_here_is_prenavs_relative_pose(recorded):
    ds, run_csv = recorded
    truth = dataset.Truth(ds)
    rows = {round(float(r["t_s"]), 6): r for r in _run_csv(run_csv)}
    for t_ns in truth.t_ns:
        r = rows[round(t_ns * 1e-9, 6)]
        p_W, C_W_e, p_L, C_L_e = truth.at(t_ns * 1e-9)
        p = C_W_e.T @ (p_L - p_W)  # the tanker's nose in the wing body frame
        C = C_W_e.T @ C_L_e        # L -> W, 3-2-1 Euler angles as the run CSV writes them
        rpy = np.rad2deg([np.arctan2(C[2, 1], C[2, 2]), -np.arcsin(C[2, 0]),
                          np.arctan2(C[1, 0], C[0, 0])])
        want = [float(r[k]) for k in ("truth_x_m", "truth_y_m", "truth_z_m")]
        # %.17g text of ECEF coordinates near 6.4e6 m: 1e-9 m each, a few ulps through the sums
        assert np.max(np.abs(p - want)) < 1e-6
        want = [float(r[k]) for k in ("truth_roll_deg", "truth_pitch_deg", "truth_yaw_deg")]
        assert np.max(np.abs(rpy - want)) < 1e-6


def test_the_tanker_appears_where_prenavs_own_truth_frames_put_it(recorded, tanker):
    ds, _ = recorded
    lens, C_c_W, p_c_W = dataset.read_camera(ds)
    run = RunRenderer(tanker, lens, C_c_W, p_c_W, dataset.Truth(ds), 1, 1)
    for t_ns, name in dataset.read_frames(ds):
        run.frame(t_ns * 1e-9)
        ours = run.coverage > 0.5  # the pixels our rays found the tanker in
        theirs = np.asarray(Image.open(os.path.join(ds, "cam0", "data", name))).astype(float)
        # prenav's silhouette: brighter than midway between its sky and its tanker (the
        # tanker is warmer than the sky there too), each level read where ours says it is
        threshold = 0.5 * (np.median(theirs[~ours]) + np.median(theirs[ours]))
        theirs = theirs > threshold
        iou = (ours & theirs).sum() / (ours | theirs).sum()
        # Two generators with their own airframe draws for one run (wing tips up to ~0.5 m
        # apart, the boom by degrees, 0.3% in scale) and prenav's clouds, some above the
        # threshold: over 60 frames of four recorded runs the overlap was 0.82-0.97 (most of
        # the difference a pixel along the edges of thin wings). A boresight 1 deg off gave
        # 0.72, a camera rolled over (a wrong axis or sign) 0.22.
        assert iou > 0.80, f"{name}: silhouette overlap {iou:.3f}"


def test_the_reference_point_projects_where_the_recorded_camera_puts_it(recorded, tanker):
    ds, run_csv = recorded
    lens, C_c_W, p_c_W = dataset.read_camera(ds)
    run = RunRenderer(tanker, lens, C_c_W, p_c_W, dataset.Truth(ds), 1, 1,
                      calibration_budget=ZERO_CALIBRATION)
    rows = {round(float(r["t_s"]), 6): r for r in _run_csv(run_csv)}
    for t_ns, _ in dataset.read_frames(ds):
        p_cam_L, C_c_L, _, _, _ = run.geometry(t_ns * 1e-9)
        nose_c = C_c_L.T @ (np.zeros(3) - p_cam_L)  # the nose tip, origin of L
        # the same point from prenav's truth (the run CSV) and the recorded mount (T_BS)
        r = rows[round(t_ns * 1e-9, 6)]
        p_W = np.array([float(r[k]) for k in ("truth_x_m", "truth_y_m", "truth_z_m")])
        want_c = C_c_W.T @ (p_W - p_c_W)
        assert np.max(np.abs(nose_c - want_c)) < 1e-6
        u, v = lens.project(nose_c)
        assert 0 <= u < lens.width and 0 <= v < lens.height  # the nose is in view at pre-contact


def test_the_script_writes_a_complete_dataset_with_new_frames(recorded, tmp_path):
    ds, _ = recorded
    out = tmp_path / "t2"
    subprocess.run([sys.executable, RENDER, ds, str(out), "--seed", "3", "--supersample", "1"],
                   check=True, capture_output=True)
    for f in ("imu0/data.csv", "state_groundtruth_estimate0/data.csv", "cam0/sensor.yaml",
              "leader_groundtruth0/data.csv", "initial_state.yaml", "cam0/data.csv"):
        assert (out / f).read_bytes() == open(os.path.join(ds, f), "rb").read(), f
    for _, name in dataset.read_frames(ds):
        a = np.asarray(Image.open(out / "cam0" / "data" / name))
        b = np.asarray(Image.open(os.path.join(ds, "cam0", "data", name)))
        assert a.shape == b.shape and a.dtype == np.uint8 and not np.array_equal(a, b)
    assert (out / "truth2_draws.yaml").exists() and not (tmp_path / "t2.partial").exists()


def test_bad_input_is_one_message_naming_the_file_and_exit_2(tmp_path):
    missing = tmp_path / "nothing"
    r = subprocess.run([sys.executable, RENDER, str(missing), str(tmp_path / "out")],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert os.path.join(str(missing), "cam0", "sensor.yaml") in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "out").exists()


def test_a_bad_argument_is_one_line_naming_it_and_exit_2(tmp_path):
    r = subprocess.run([sys.executable, RENDER, str(tmp_path), str(tmp_path / "o"),
                        "--supersample", "0"], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.strip().splitlines() == [
        "truth2-render: --supersample: must be 1..8, got 0"]
