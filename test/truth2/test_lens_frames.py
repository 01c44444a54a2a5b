"""The camera model and the rotations, against their definitions."""
import numpy as np

from truth2 import frames
from truth2.lens import Lens, draw_true_camera

# the main job's camera (config/scenarios/precontact_nav_realistic.yaml)
LENS = Lens(343.1, 343.1, 159.5, 127.5, 320, 256, -0.08, 0.01, 0.0005, -0.0003)


def test_undistort_inverts_distort_to_the_image_corners():
    x, y = np.meshgrid(np.linspace(-0.5, 0.5, 11), np.linspace(-0.4, 0.4, 9))  # past the corners
    xd, yd = LENS.distort(x, y)
    xu, yu = LENS.undistort(xd, yd)
    # fixed-point iteration contracts by |2 k1 r^2| < 0.1 a step: 20 steps leave < 1e-12
    assert np.max(np.abs(xu - x)) < 1e-12 and np.max(np.abs(yu - y)) < 1e-12


def test_a_point_on_the_optical_axis_projects_to_the_principal_point():
    u, v = LENS.project(np.array([0.0, 0.0, 30.0]))
    assert abs(u - LENS.cx) < 1e-12 and abs(v - LENS.cy) < 1e-12


def test_radtan_matches_its_written_form_for_one_point():
    # OpenCV's radtan by hand for (x, y) = (0.3, -0.2): r^2 = 0.13
    x, y, r2 = 0.3, -0.2, 0.13
    radial = 1 - 0.08 * r2 + 0.01 * r2**2
    xd = x * radial + 2 * 0.0005 * x * y + (-0.0003) * (r2 + 2 * x * x)
    yd = y * radial + 0.0005 * (r2 + 2 * y * y) + 2 * (-0.0003) * x * y
    u, v = LENS.project(np.array([x * 10, y * 10, 10.0]))
    assert abs(u - (343.1 * xd + 159.5)) < 1e-9 and abs(v - (343.1 * yd + 127.5)) < 1e-9


def test_each_ray_passes_through_its_sub_pixel():
    n = 2
    rays = LENS.rays(n)
    assert rays.shape == (256 * n, 320 * n, 3)
    uv = LENS.project(rays)
    # sub-pixel centres: pixel u + (k + 0.5) / n - 0.5; the inversion is exact to 1e-12 in
    # normalised coordinates, 343 px per unit: 1e-9 px
    u_want = (np.arange(320)[:, None] + (np.arange(n) + 0.5) / n - 0.5).reshape(-1)
    v_want = (np.arange(256)[:, None] + (np.arange(n) + 0.5) / n - 0.5).reshape(-1)
    assert np.max(np.abs(uv[..., 0] - u_want[None, :])) < 1e-9
    assert np.max(np.abs(uv[..., 1] - v_want[:, None])) < 1e-9


def test_true_camera_is_the_calibrated_one_for_a_zero_budget():
    zero = {k: 0.0 for k in ("focal_sigma", "principal_point_sigma_px", "boresight_sigma_deg",
                             "lever_arm_sigma_m", "time_offset_sigma_s", "distortion_sigma")}
    C = frames.rotvec_to_dcm([0.1, 0.2, 0.3])
    cam = draw_true_camera(LENS, C, np.array([5.0, 0, 0.3]), np.random.default_rng(1), zero)
    assert cam.lens == LENS and np.array_equal(cam.C_c_W, C) and cam.time_offset_s == 0.0


def test_true_camera_draws_have_the_budgets_spread():
    rng = np.random.default_rng(3)
    draws = [draw_true_camera(LENS, np.eye(3), np.zeros(3), rng) for _ in range(4000)]
    focal = np.array([d.lens.fx / LENS.fx - 1 for d in draws])
    pp = np.array([d.lens.cx - LENS.cx for d in draws])
    # 4000 draws: the sample sigma is within 3 x sigma / sqrt(2 N) = 3.4% of the true one
    assert abs(focal.std() / 0.002 - 1) < 0.034 and abs(pp.std() / 0.5 - 1) < 0.034


def test_quaternion_and_dcm_round_trip():
    rng = np.random.default_rng(2)
    for _ in range(50):
        C = frames.rotvec_to_dcm(rng.normal(0, 1.5, 3))
        q = frames.dcm_to_quat_wxyz(C)
        assert abs(np.linalg.norm(q) - 1) < 1e-12
        assert np.max(np.abs(frames.quat_wxyz_to_dcm(q) - C)) < 1e-12


def test_hamilton_quaternion_of_a_yaw():
    # q = (cos 45 deg, 0, 0, sin 45 deg): +90 deg about z takes x to y
    C = frames.quat_wxyz_to_dcm([np.cos(np.pi / 4), 0, 0, np.sin(np.pi / 4)])
    assert np.allclose(C @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_geodetic_round_trip_and_ned_axes():
    lat, lon, alt = np.deg2rad(39.78), np.deg2rad(-84.05), 7620.0
    n = frames.WGS84_A_M / np.sqrt(1 - frames.WGS84_E2 * np.sin(lat) ** 2)
    p = np.array([(n + alt) * np.cos(lat) * np.cos(lon), (n + alt) * np.cos(lat) * np.sin(lon),
                  (n * (1 - frames.WGS84_E2) + alt) * np.sin(lat)])
    lat2, lon2, alt2 = frames.ecef_to_lat_lon_alt(p)
    assert abs(lat2 - lat) < 1e-12 and abs(lon2 - lon) < 1e-12 and abs(alt2 - alt) < 1e-6
    C = frames.C_e_n(lat, lon)
    assert np.allclose(C @ C.T, np.eye(3), atol=1e-15)
    up = np.array([np.cos(lat) * np.cos(lon), np.cos(lat) * np.sin(lon), np.sin(lat)])
    assert np.allclose(C @ up, [0, 0, -1], atol=1e-15)  # down is the geodetic normal's opposite
