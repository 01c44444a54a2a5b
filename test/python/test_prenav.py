"""The Python bindings (src/python/prenav_python.cpp), driven as a Python user would.

A short scenario's run is recorded as a dataset; the navigator replays it from Python and
ends with the simulator's own estimate (the same arithmetic: the synchronous navigator on the
same samples and frames); the renderer draws an atlas whose tiles are single renders; the
scenario runner returns summary.json as a dict. Then what a user gets wrong: every bad
argument is an exception naming it (never a crash, a silent conversion or an unrelated
message), Ctrl-C stops a scenario, the stubs describe the module as it is.

Run against build/python (ctest python_bindings, PYTHONPATH=build/python) or an installed
package (scripts/python-wheel-test.sh); the test data are found beside this file.
"""
import ast
import os
import re
import shutil
import signal
import subprocess
import sys
import textwrap
import time
import unittest

import numpy as np

import prenav

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCENARIO = os.path.join(ROOT, "test", "consumer", "short_scenario.yaml")
NAVIGATOR = os.path.join(ROOT, "test", "consumer", "navigator.yaml")
OUT = os.path.join(os.environ.get("PRENAV_TEST_OUTPUT", "/tmp/prenav_python"), str(os.getpid()))

MODEL = os.path.join(ROOT, "assets", "kc135r.yaml")
CAMERA = {"fx_px": 343.1, "fy_px": 343.1, "cx_px": 159.5, "cy_px": 127.5,
          "width_px": 320, "height_px": 256}
# The folder that holds the package imported here (build/python or site-packages), for child
# interpreters that must import the same one.
PACKAGE_PARENT = os.path.dirname(os.path.dirname(os.path.abspath(prenav.__file__)))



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
        # Protection levels: each axis above its own 1-sigma times the fault-free quantile
        # (5.76 at 1e-7 over six axes), the radial one their root sum of squares.
        i = s["integrity"]
        sigma = np.sqrt(np.diag(s["cov_W"]))
        self.assertTrue(np.all(i["pl_W_m"] >= 5.76 * sigma[:3]))
        self.assertAlmostEqual(i["pl_radial_m"], float(np.linalg.norm(i["pl_W_m"])), places=9)
        self.assertEqual(i["phase"], "precontact")
        self.assertEqual(i["alert_limit_m"], 3.0)
        self.assertEqual(i["alert"], bool(i["pl_radial_m"] > 3.0))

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


    # ---- NumPy 2 -------------------------------------------------------------------------

    def test_numpy_2_is_refused_at_import_by_a_build_with_an_old_pybind11(self):
        # A stand-in numpy 2.0.0 first on the path: a build with pybind11 < 2.12 (which crashes
        # on NumPy 2's arrays) must refuse it at import saying what to do; a newer build must
        # import (nothing of NumPy is touched at import).
        fake = os.path.join(OUT, "fake_numpy_2")
        os.makedirs(os.path.join(fake, "numpy"), exist_ok=True)
        with open(os.path.join(fake, "numpy", "__init__.py"), "w") as f:
            f.write('__version__ = "2.0.0"\n')
        code = f"import sys; sys.path[:0] = [{fake!r}, {PACKAGE_PARENT!r}]; import prenav"
        p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                           timeout=120)
        major, minor = (int(x) for x in prenav.pybind11_version.split(".")[:2])
        if (major, minor) < (2, 12):
            self.assertNotEqual(p.returncode, 0, "imported under NumPy 2")
            last = p.stderr.strip().splitlines()[-1]
            self.assertTrue(last.startswith("ImportError: prenav:"), p.stderr)
            self.assertIn("pybind11 " + prenav.pybind11_version, last)
            self.assertIn("NumPy 2.0.0", last)
            self.assertIn("pip install .", last)
        else:
            self.assertEqual(p.returncode, 0, p.stderr)

    # ---- Ctrl-C ------------------------------------------------------------------------------

    def test_run_scenario_stops_on_sigint_with_keyboard_interrupt(self):
        # 100000 runs (hours); SIGINT a second after the call starts. The runs stop at their
        # next epoch (milliseconds) and the interpreter thread looks for signals every 0.1 s;
        # 30 s only bounds a loaded CI machine (before the fix the call went on for hours).
        # Python installs its SIGINT handler only where the parent left SIGINT at its default:
        # a shell ignores it for the commands it starts in the background (nohup ... &), and
        # the child would then ignore Ctrl-C too. The handler is installed here explicitly.
        code = textwrap.dedent(f"""
            import signal, sys
            signal.signal(signal.SIGINT, signal.default_int_handler)
            sys.path.insert(0, {PACKAGE_PARENT!r})
            import prenav
            print("started", flush=True)
            try:
                prenav.run_scenario({SCENARIO!r}, runs=100000)
            except KeyboardInterrupt:
                print("KeyboardInterrupt", flush=True)
                sys.exit(3)
            print("finished", flush=True)
            """)
        p = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True)
        try:
            self.assertEqual(p.stdout.readline().strip(), "started")
            time.sleep(1.0)
            p.send_signal(signal.SIGINT)
            try:
                out, err = p.communicate(timeout=30)
            except subprocess.TimeoutExpired:
                self.fail("run_scenario still running 30 s after SIGINT")
        finally:
            if p.poll() is None:
                p.kill()
                p.communicate()
        self.assertEqual((p.returncode, out.strip()), (3, "KeyboardInterrupt"), err)

    # ---- frames ------------------------------------------------------------------------------

    def _navigator(self):
        d = prenav.Dataset(self.dataset_dir)
        return d, prenav.Navigator(NAVIGATOR, d.initial_state)

    def test_feed_frame_refuses_what_is_not_a_uint8_frame_of_the_camera(self):
        d, nav = self._navigator()
        frame_event = next(e for e in d.events() if e[0] == "frame")
        frame = d.read_frame(frame_event[2])
        self.assertEqual((frame.shape, frame.dtype), ((256, 320), np.uint8))
        for bad in (frame / 255.0, frame.astype(np.float32), frame.astype(np.uint16),
                    frame.astype(np.int8)):
            with self.assertRaises(TypeError) as e:
                nav.feed_frame(frame_event[1], bad)
            self.assertIn(str(bad.dtype), str(e.exception))
            self.assertIn("uint8", str(e.exception))
        with self.assertRaises(TypeError):
            nav.feed_frame(frame_event[1], frame.tolist())
        for bad in (frame[None], np.dstack([frame] * 3), frame[:128], frame[0]):
            with self.assertRaises(ValueError) as e:
                nav.feed_frame(frame_event[1], bad)
            self.assertIn(str(bad.shape), str(e.exception))

    def test_non_contiguous_frames_give_what_their_copies_give(self):
        def replay(as_fed):
            d, nav = self._navigator()
            outcomes = []
            for e in d.events():
                if e[0] == "imu":
                    nav.feed(e, d)
                else:
                    outcomes.append(nav.feed_frame(e[1], as_fed(d.read_frame(e[2]))))
            return outcomes, nav.solution(covariance_now=True)

        def strided(frame):  # every other row and column of a larger array
            big = np.zeros((2 * frame.shape[0], 2 * frame.shape[1]), np.uint8)
            big[::2, ::2] = frame
            view = big[::2, ::2]
            assert not view.flags.c_contiguous
            return view

        reference, ref_solution = replay(lambda f: f)
        self.assertEqual(reference, ["ok"] * 6)
        for as_fed in (strided, np.asfortranarray):
            outcomes, solution = replay(as_fed)
            self.assertEqual(outcomes, reference)
            np.testing.assert_array_equal(solution["p_LW_W_m"], ref_solution["p_LW_W_m"])
            np.testing.assert_array_equal(solution["cov_W"], ref_solution["cov_W"])

    def test_read_frame_names_the_file_it_cannot_read(self):
        d = prenav.Dataset(self.dataset_dir)
        missing = os.path.join(OUT, "no_such_frame.png")
        with self.assertRaises(FileNotFoundError) as e:
            d.read_frame(missing)
        self.assertIn(missing, str(e.exception))
        self.assertNotIn("data.csv", str(e.exception))
        not_an_image = os.path.join(OUT, "not_an_image.png")
        with open(not_an_image, "w") as f:
            f.write("text\n")
        with self.assertRaises(ValueError) as e:
            d.read_frame(not_an_image)
        self.assertIn(not_an_image, str(e.exception))
        self.assertNotIn("data.csv", str(e.exception))

    # ---- the renderer's arguments ------------------------------------------------------------

    def test_renderer_arguments_are_checked_naming_the_argument(self):
        nan, inf = float("nan"), float("inf")
        cases = [  # (camera changes, keyword arguments, exception, the name in its message)
            ({"width_px": -1}, {}, ValueError, "width_px"),
            ({"height_px": 0}, {}, ValueError, "height_px"),
            ({"fx_px": -343.1}, {}, ValueError, "fx_px"),
            ({"fy_px": 0.0}, {}, ValueError, "fy_px"),
            ({"fx_px": nan}, {}, ValueError, "fx_px"),
            ({"fy_px": inf}, {}, ValueError, "fy_px"),
            ({"cx_px": nan}, {}, ValueError, "cx_px"),
            ({"cy_px": -inf}, {}, ValueError, "cy_px"),
            ({"fx_px": "abc"}, {}, TypeError, "fx_px"),
            ({"cy_px": [1.0]}, {}, TypeError, "cy_px"),
            ({"cx_px": np.array([1.0, 2.0])}, {}, TypeError, "cx_px"),
            ({"width_px": 320.5}, {}, TypeError, "width_px"),
            ({"height_px": True}, {}, TypeError, "height_px"),
            ({"fov_deg": 50.0}, {}, ValueError, "fov_deg"),
            ({"fy_px": None}, {}, TypeError, "fy_px"),
            ({"distortion_model": "wobbly"}, {}, ValueError, "distortion_model"),
            ({"distortion_model": "radtan", "distortion_coefficients": [0.1, 0.0, 0.0]}, {},
             ValueError, "distortion_coefficients"),
            ({}, {"downscale": 0}, ValueError, "downscale"),
            ({}, {"max_tiles": 0}, ValueError, "max_tiles"),
        ]
        for change, kwargs, error, name in cases:
            with self.subTest(change=change, kwargs=kwargs):
                with self.assertRaises(error) as e:
                    prenav.Renderer(MODEL, dict(CAMERA, **change), **kwargs)
                self.assertIn(name, str(e.exception))
        missing = {k: v for k, v in CAMERA.items() if k != "fy_px"}
        with self.assertRaises(ValueError) as e:
            prenav.Renderer(MODEL, missing)
        self.assertIn("fy_px", str(e.exception))
        # numpy scalars are numbers and integers like Python's.
        prenav.Renderer(MODEL, dict(CAMERA, fx_px=np.float32(343.1), width_px=np.int64(320)),
                        max_tiles=1)

    def test_render_refuses_a_pose_that_is_not_finite_or_not_a_rotation(self):
        r = prenav.Renderer(MODEL, CAMERA, max_tiles=4)
        s, C = camera_pose(30.0, 8.0)
        bad_s = s.copy()
        bad_s[2] = np.nan
        bad_C = C.copy()
        bad_C[0, 0] = np.inf
        for poses, name in (([(s, C), (bad_s, C)], "poses[1]"), ([(s, bad_C)], "poses[0]"),
                            ([(s, 2.0 * C)], "C_L_c"), ([(s, -C)], "C_L_c")):
            with self.assertRaises(ValueError) as e:
                r.render(poses)
            self.assertIn(name, str(e.exception))
        with self.assertRaises(ValueError) as e:
            r.render([(s, C)] * 5)
        self.assertIn("max_tiles", str(e.exception))

    def test_an_atlas_is_a_copy_that_the_next_render_leaves_alone(self):
        r = prenav.Renderer(MODEL, CAMERA, max_tiles=1)
        a = r.render([camera_pose(30.0, 8.0)])
        kept = a.copy()
        b = r.render([camera_pose(60.0, 12.0)])
        self.assertFalse(np.array_equal(a, b))  # the second render differs...
        np.testing.assert_array_equal(a, kept)  # ...and the first atlas is as it was

    # ---- the scenario runner's arguments -----------------------------------------------------

    def test_scenario_arguments_are_checked_naming_the_argument(self):
        for kwargs, name in (({"runs": -1}, "runs"), ({"runs": 0}, "runs"),
                             ({"threads": 0}, "threads")):
            with self.assertRaises(ValueError) as e:
                prenav.run_scenario(SCENARIO, **kwargs)
            self.assertIn(name + " must be >= 1", str(e.exception))
        with self.assertRaises(ValueError) as e:
            prenav.record_dataset(SCENARIO, os.path.join(OUT, "unused"), run=-1)
        self.assertIn("run must be >= 0", str(e.exception))

    # ---- the navigator's inputs ------------------------------------------------------------

    def test_initial_state_of_the_wrong_type_is_a_type_error_naming_the_key(self):
        state = prenav.Dataset(self.dataset_dir).initial_state
        for key, value in (("wing_p_eb_e_m", "here"), ("wing_C_b_e", np.eye(2)),
                           ("t_s", "now"), ("covariance", np.eye(6))):
            with self.subTest(key=key):
                with self.assertRaises(TypeError) as e:
                    prenav.Navigator(NAVIGATOR, dict(state, **{key: value}))
                self.assertIn(key, str(e.exception))
        without = {k: v for k, v in state.items() if k != "lead_p_L_e_m"}
        with self.assertRaises(ValueError) as e:
            prenav.Navigator(NAVIGATOR, without)
        self.assertIn("lead_p_L_e_m", str(e.exception))

    def test_a_nan_initial_state_is_a_value_error(self):
        state = prenav.Dataset(self.dataset_dir).initial_state
        p = np.array(state["wing_p_eb_e_m"], dtype=float)
        p[1] = np.nan
        with self.assertRaises(ValueError):
            prenav.Navigator(NAVIGATOR, dict(state, wing_p_eb_e_m=p))

    def test_a_covariance_with_a_negative_variance_is_a_value_error(self):
        state = prenav.Dataset(self.dataset_dir).initial_state
        P = np.array(state["covariance"], dtype=float)
        P[3, 3] = -P[3, 3]
        with self.assertRaises(ValueError):
            prenav.Navigator(NAVIGATOR, dict(state, covariance=P))

    def test_an_imu_interval_unlike_its_timestamps_is_refused(self):
        d, nav = self._navigator()
        events = [e for e in d.events() if e[0] == "imu"]
        self.assertEqual(nav.feed(events[0], d), "ok")
        _, t_s, dt_s, dtheta, dv = events[1]
        self.assertLess(dt_s, 1.0)
        status = nav.feed_imu(t_s, 1e12, dtheta, dv)  # t_s says one sample period
        self.assertNotIn(status, ("ok", "gap"))
        p = nav.solution()["p_LW_W_m"]
        self.assertTrue(np.all(np.isfinite(p)) and np.max(np.abs(p)) < 1e4, p)

    # ---- the closed loop's truth side (issue 22) ---------------------------------------------

    def truth_rig_states(self, rig, behind_m=30.0, below_m=8.0):
        """Receiver level and north at 39.78 N, 7620 m; the tanker's nose behind_m ahead and
        below_m above its body origin, the same attitude; both at 200 m/s north."""
        lat, lon, alt = np.radians(39.78), np.radians(-84.05), 7620.0
        a, e2 = 6378137.0, 6.69437999014e-3
        n = a / np.sqrt(1 - e2 * np.sin(lat) ** 2)
        p = np.array([(n + alt) * np.cos(lat) * np.cos(lon), (n + alt) * np.cos(lat) * np.sin(lon),
                      (n * (1 - e2) + alt) * np.sin(lat)])
        sl, cl, so, co = np.sin(lat), np.cos(lat), np.sin(lon), np.cos(lon)
        C_n_e = np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])
        v = C_n_e @ np.array([200.0, 0.0, 0.0])
        return C_n_e, p, v, C_n_e, p + C_n_e @ np.array([behind_m, 0.0, -below_m]), v

    def test_truth_rig_frames_show_the_tanker_where_the_renderer_draws_it(self):
        rig = prenav.TruthRig(os.path.join(ROOT, "config", "scenarios",
                                           "precontact_nav_realistic.yaml"))
        with self.assertRaises(RuntimeError):  # no run drawn yet
            rig.frame(0.0, *self.truth_rig_states(rig))
        rig.start_run(11)
        f1 = rig.frame(0.0, *self.truth_rig_states(rig))
        rig.start_run(11)
        self.assertTrue(np.array_equal(f1, rig.frame(0.0, *self.truth_rig_states(rig))))
        self.assertEqual(f1.shape, (256, 320))
        # The believed camera's pinhole render of the same relative pose (C_L_W = I): the
        # truth frame (its own lens, sensor, sky, airframe and camera errors, a few pixels
        # at most) correlates with it far better than with the tanker moved 3 m sideways
        # (about 25 pixels at this range).
        info = rig.info
        C_W_c, p_c = np.asarray(info["C_W_c"]), np.asarray(info["p_c_W_m"])
        render = prenav.Renderer(MODEL, CAMERA)

        def corr(offset_W):
            s_c = C_W_c @ (np.array([30.0, 0.0, -8.0]) + offset_W - p_c)
            r = render.render([(s_c, C_W_c)]).astype(float)
            return np.corrcoef(r.ravel(), f1.astype(float).ravel())[0, 1]

        here, moved = corr(np.zeros(3)), corr(np.array([0.0, 3.0, 0.0]))
        self.assertGreater(here, 0.6)
        self.assertLess(moved, here - 0.2)

    def test_truth_rig_imu_errors_are_the_presets_and_repeat_with_the_seed(self):
        rig = prenav.TruthRig(os.path.join(ROOT, "config", "scenarios",
                                           "precontact_nav_realistic.yaml"))
        dt = rig.info["imu_interval_s"]
        ideal = (np.array([1e-4, 0.0, 0.0]), np.array([0.0, 0.0, -9.8 * dt]))

        def draw():
            rig.start_run(3)
            return [rig.corrupt_imu(k * dt, dt, *ideal) for k in range(1, 50)]

        a, b = draw(), draw()
        for (ta, va), (tb, vb) in zip(a, b):
            self.assertTrue(np.array_equal(ta, tb) and np.array_equal(va, vb))
        # H764-G: per-sample velocity noise 0.0143 m/s/sqrt(hr) * sqrt(dt) = 1.5e-5 m/s, bias
        # 2.45e-4 m/s^2 * dt = 1e-6, scale 100 ppm of 0.038 = 4e-6: 2e-4 is over 10 sigma;
        # and the error is not zero (the model is applied).
        err = np.array([v - ideal[1] for _, v in a])
        self.assertLess(np.abs(err).max(), 2e-4)
        self.assertGreater(np.abs(err).max(), 0.0)

    def test_truth_rig_triangles_leave_out_the_named_parts(self):
        rig = prenav.TruthRig(os.path.join(ROOT, "config", "scenarios",
                                           "precontact_nav_realistic.yaml"))
        every, no_boom = rig.triangles_L([]), rig.triangles_L(["boom"])
        self.assertEqual(every.shape[1:], (3, 3))
        self.assertLess(0, no_boom.shape[0])
        self.assertLess(no_boom.shape[0], every.shape[0])
        # The KC-135R-like model: the nose at x = 0, 41.5 m of fuselage aft of it; only the
        # boom, lowered, reaches further aft.
        self.assertGreaterEqual(no_boom[..., 0].min(), -42.0)
        self.assertLess(every[..., 0].min(), -42.0)
        self.assertLessEqual(every[..., 0].max(), 0.01)

    def test_navigator_for_scenario_starts_from_its_initial_state(self):
        rig = prenav.TruthRig(os.path.join(ROOT, "config", "scenarios",
                                           "precontact_nav_realistic.yaml"))
        C_b_e, p, v, C_L_e, p_L, v_L = self.truth_rig_states(rig)
        x0 = {"t_s": 0.0, "wing_C_b_e": C_b_e, "wing_v_eb_e_m_per_s": v, "wing_p_eb_e_m": p,
              "lead_p_L_e_m": p_L, "lead_v_L_L_m_per_s": np.array([200.0, 0.0, 0.0]),
              "lead_rpy_rad": np.zeros(3)}
        path = os.path.join(ROOT, "config", "scenarios", "precontact_nav_realistic.yaml")
        nav = prenav.Navigator.for_scenario(path, x0, "thread")
        np.testing.assert_allclose(nav.solution()["p_LW_W_m"], [30.0, 0.0, -8.0], atol=1e-6)
        with self.assertRaisesRegex(ValueError, "mode must be 'thread' or 'synchronous'"):
            prenav.Navigator.for_scenario(path, x0, "fast")

    # ---- the stubs -------------------------------------------------------------------------

    def test_the_stubs_describe_the_module(self):
        # Every public name of the extension is in _prenav.pyi and nothing else is; functions
        # and methods have the parameters the extension's signatures (pybind11's docstrings)
        # give, in order; prenav re-exports what the stubs declare.
        package = os.path.dirname(os.path.abspath(prenav.__file__))
        self.assertTrue(os.path.isfile(os.path.join(package, "py.typed")))
        with open(os.path.join(package, "_prenav.pyi")) as f:
            stub = ast.parse(f.read())
        ext = prenav._prenav

        def public(names):
            return {n for n in names if not n.startswith("_") or n == "__version__"}

        def stub_params(fn):
            return [a.arg for a in fn.args.args]

        def ext_params(obj, name):
            first = obj.__doc__.splitlines()[0]
            self.assertTrue(first.startswith(name + "("), first)
            return re.findall(r"[(,] ?(\w+):", first.split(" -> ")[0])

        top = {}
        for node in stub.body:
            if isinstance(node, (ast.ClassDef, ast.FunctionDef)):
                top[node.name] = node
            elif isinstance(node, ast.AnnAssign):
                top[node.target.id] = node
        self.assertEqual(public(top), public(n for n in dir(ext) if not n.startswith("__"))
                         | {"__version__"})
        for name, node in top.items():
            if name.startswith("_") and name != "__version__":
                continue
            obj = getattr(ext, name)
            if isinstance(node, ast.FunctionDef):
                self.assertEqual(stub_params(node), ext_params(obj, name), name)
            elif isinstance(node, ast.ClassDef):
                members = {n.name: n for n in node.body if isinstance(n, ast.FunctionDef)}
                self.assertEqual(public(members) | {"__init__"},
                                 {n for n in vars(obj) if not n.startswith("_")} | {"__init__"},
                                 name)
                for m, fn in members.items():
                    if isinstance(vars(obj)[m], property):
                        self.assertIn("property", [getattr(d, "id", "") for d in fn.decorator_list])
                        continue
                    self.assertEqual(stub_params(fn), ext_params(getattr(obj, m), m),
                                     f"{name}.{m}")
        self.assertEqual(set(prenav.__all__), public(top))


if __name__ == "__main__":
    unittest.main()
