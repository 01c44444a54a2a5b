"""The Python bindings (src/python/prenav_python.cpp), driven as a Python user would.

A short scenario's run is recorded as a dataset; the navigator replays it from Python and
ends with the simulator's own estimate (the same arithmetic: the synchronous navigator on the
same samples and frames); the renderer draws an atlas whose tiles are single renders; the
scenario runner returns summary.json as a dict.
"""
import os
import shutil
import unittest

import numpy as np

import prenav

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO = os.path.join(ROOT, "test", "consumer", "short_scenario.yaml")
NAVIGATOR = os.path.join(ROOT, "test", "consumer", "navigator.yaml")
OUT = os.path.join(os.environ.get("PRENAV_TEST_OUTPUT", "/tmp/prenav_python"), str(os.getpid()))

CAMERA = {"fx_px": 343.1, "fy_px": 343.1, "cx_px": 159.5, "cy_px": 127.5,
          "width_px": 320, "height_px": 256}


def camera_pose(behind_m, below_m):
    """The tanker seen from behind and below, camera pitched up 28 deg (as the scenarios)."""
    c, s = np.cos(np.radians(28.0)), np.sin(np.radians(28.0))
    # Camera axes in the lead frame: x right = lead y, z = forward and up, y = z cross x.
    z = np.array([c, 0.0, -s])
    x = np.array([0.0, 1.0, 0.0])
    y = np.cross(z, x)
    C_c_L = np.vstack([x, y, z])  # rows: camera axes in L
    p_cam_L = np.array([-behind_m, 0.0, below_m])
    return C_c_L @ (-p_cam_L), C_c_L


class Bindings(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        shutil.rmtree(OUT, ignore_errors=True)
        os.makedirs(OUT)
        cls.dataset_dir = os.path.join(OUT, "dataset")
        cls.sim = prenav.record_dataset(SCENARIO, cls.dataset_dir)

    def test_replay_in_python_ends_with_the_simulated_estimate(self):
        d = prenav.Dataset(self.dataset_dir)
        nav = prenav.Navigator(NAVIGATOR, d.initial_state)
        events = d.events()
        outcomes = [nav.feed(e, d) for e in events]
        frames = [o for o, e in zip(outcomes, events) if e[0] == "frame"]
        self.assertEqual(frames, ["ok"] * 6)
        s = nav.solution(covariance_now=True)
        # The simulator's last row is logged at the last frame, which is the last IMU sample.
        self.assertEqual(s["t_s"], self.sim["t_s"][-1])
        np.testing.assert_array_equal(s["p_LW_W_m"], self.sim["est_p_W_m"][-1])
        self.assertEqual(s["cov_W"].shape, (6, 6))
        self.assertTrue(np.all(np.linalg.eigvalsh(s["cov_W"]) > 0.0))
        self.assertEqual(s["health"]["accepted"], 6)
        self.assertTrue(s["health"]["vision_ok"])

    def test_renderer_atlas_tiles_are_single_renders(self):
        r = prenav.Renderer(os.path.join(ROOT, "assets", "kc135r.yaml"), CAMERA, max_tiles=4)
        near, far = camera_pose(30.0, 8.0), camera_pose(60.0, 12.0)
        atlas = r.render([near, far])
        self.assertEqual(atlas.shape, (2 * 256, 320))
        self.assertEqual(atlas.dtype, np.uint8)
        # The tanker is in both tiles; nearer it covers more of the view.
        near_px = np.count_nonzero(atlas[:256])
        far_px = np.count_nonzero(atlas[256:])
        self.assertGreater(far_px, 1000)
        self.assertGreater(near_px, far_px)
        np.testing.assert_array_equal(r.render([far]), atlas[256:])

    def test_scenario_runner_returns_the_summary(self):
        s = prenav.run_scenario(SCENARIO, runs=2)
        self.assertEqual(s["scenario"], "consumer_short")
        self.assertEqual(s["runs"], 2)
        self.assertEqual(s["integrity"]["accepted"], 12)
        self.assertEqual(len(s["position_error_m"]["rms"]), 3)
        self.assertLess(max(s["position_error_m"]["rms"]), 0.1)

    def test_bad_config_is_an_exception_naming_the_file_and_key(self):
        bad = os.path.join(OUT, "bad.yaml")
        with open(bad, "w") as f:
            f.write("filter:\n  filter_rate_hz: fast\n")
        with self.assertRaises(Exception) as e:
            prenav.Navigator(bad, prenav.Dataset(self.dataset_dir).initial_state)
        self.assertIn("bad.yaml:2", str(e.exception))
        self.assertIn("filter_rate_hz", str(e.exception))


if __name__ == "__main__":
    unittest.main()
