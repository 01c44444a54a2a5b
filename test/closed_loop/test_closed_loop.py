"""Fast tests of the closed loop's pieces that need no flight dynamics model (jsbsim is not
imported): the controller's sign conventions, the phase logic, the envelope and separation
metrics against hand-computed cases, and the scenario files' key validation."""
import math
import os
import sys
import tempfile
import unittest

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))

from closed_loop import config, controller as ctl, geo, metrics  # noqa: E402

SCENARIOS = os.path.join(ROOT, "config", "scenarios")


def level_state(r_L, v_L=(0.0, 0.0, 0.0)):
    return ctl.RelativeState(np.array(r_L, float), np.array(v_L, float), np.zeros(3),
                             np.zeros(3), 160.0)


class ControllerSigns(unittest.TestCase):
    # JSBSim: elevator + is stick forward (nose down), aileron + rolls right.
    def commands(self, r_L, ref=(0.0, 0.0, 0.0)):
        c = ctl.FormationController(trim_throttle=0.3, trim_theta_rad=0.0)
        return c.update(level_state(r_L), np.array(ref, float), np.zeros(3), 0.02)

    def test_behind_the_reference_adds_throttle(self):
        self.assertGreater(self.commands((-2.0, 0.0, 0.0))[3], 0.3)
        self.assertLess(self.commands((2.0, 0.0, 0.0))[3], 0.3)

    def test_left_of_the_reference_rolls_right(self):
        self.assertGreater(self.commands((0.0, -2.0, 0.0))[0], 0.0)
        self.assertLess(self.commands((0.0, 2.0, 0.0))[0], 0.0)

    def test_below_the_reference_pulls(self):
        # z is down: a receptacle 2 m below the reference must climb: stick back (-).
        self.assertLess(self.commands((0.0, 0.0, 2.0))[1], 0.0)
        self.assertGreater(self.commands((0.0, 0.0, -2.0))[1], 0.0)

    def test_on_the_reference_at_trim_commands_trim(self):
        a, e, r, t = self.commands((0.0, 0.0, 0.0))
        self.assertEqual((a, e, r), (0.0, 0.0, 0.0))
        self.assertAlmostEqual(t, 0.3, places=12)


class SolutionToState(unittest.TestCase):
    def test_receptacle_of_a_worked_case(self):
        # Receiver 40 m behind and 8 m below the tanker's nose, both level, north: the tanker
        # is at +40 forward, -8 (up) in W; the receptacle (2, 0, -0.5) in W sits at
        # (-38, 0, 7.5) in L.
        sol = {"C_L_W": np.eye(3), "C_L_n": np.eye(3), "p_LW_W_m": np.array([40.0, 0.0, -8.0]),
               "v_LW_W_m_per_s": np.array([0.5, 0.0, 0.0]),
               "v_L_L_m_per_s": np.array([160.0, 0.0, 0.0])}
        s = ctl.state_from_solution(sol, np.array([2.0, 0.0, -0.5]))
        np.testing.assert_allclose(s.r_L, [-38.0, 0.0, 7.5], atol=1e-12)
        # The tanker pulling ahead at 0.5 m/s: the receiver falls back at 0.5 m/s in L.
        np.testing.assert_allclose(s.v_L, [-0.5, 0.0, 0.0], atol=1e-12)

    def test_euler_round_trip(self):
        rpy = (0.3, -0.2, 2.5)
        np.testing.assert_allclose(geo.dcm_to_euler(geo.euler_to_dcm(*rpy)), rpy, atol=1e-12)


CFG = {"observation_dwell_s": 2.0, "join_speed_m_per_s": 2.0, "precontact_tolerance_m": 1.0,
       "precontact_dwell_s": 1.0, "join_alert_limit_m": 10.0, "frames_from": "observation", "gate": "fault_free", "abort_after_s": 0.5, "closure_m_per_s": 1.0, "hold_s": 3.0,
       "disconnect_m_per_s": 2.0}
POINTS = {"observation": np.array([-70.0, -15.0, 22.0]),
          "precontact": np.array([-55.0, 0.0, 11.0]), "contact": np.array([-40.0, 0.0, 8.0])}


def fly(logic, gate, t_end, dt=0.1):
    """Run the logic with the receptacle exactly on its reference; the phases seen in order."""
    seen, t = [], 0.0
    while t < t_end:
        r, _ = logic.reference(t)
        p = logic.step(t, r.copy(), gate)
        if not seen or seen[-1] != p:
            seen.append(p)
        t += dt
    return seen


class PhaseLogic(unittest.TestCase):
    def test_healthy_approach_runs_every_phase_in_order(self):
        logic = ctl.PhaseLogic(POINTS, CFG)
        seen = fly(logic, lambda name: True, 120.0)
        self.assertEqual(seen, [ctl.OBSERVATION, ctl.TO_PRECONTACT, ctl.PRECONTACT,
                                ctl.TO_CONTACT, ctl.HOLD, ctl.DISCONNECT, ctl.DONE])
        self.assertTrue(logic.completed)
        self.assertEqual(logic.aborts, 0)

    def test_a_closed_contact_gate_never_leaves_precontact(self):
        logic = ctl.PhaseLogic(POINTS, CFG)
        seen = fly(logic, lambda name: name != "contact", 120.0)
        self.assertEqual(seen[-1], ctl.PRECONTACT)
        self.assertNotIn(ctl.TO_CONTACT, seen)

    def test_health_lost_in_contact_aborts_to_precontact_and_counts(self):
        logic = ctl.PhaseLogic(POINTS, CFG)
        state = {"ok": True}

        def gate(name):
            if logic.phase == ctl.HOLD:
                state["ok"] = False  # vision lost as soon as contact is made
            return state["ok"] or name == "precontact"

        seen = fly(logic, gate, 120.0)
        self.assertEqual(logic.aborts, 1)
        self.assertFalse(logic.completed)
        i = seen.index(ctl.HOLD)
        self.assertEqual(seen[i + 1:i + 3], [ctl.DISCONNECT, ctl.PRECONTACT])

    def test_reference_path_is_rest_to_rest(self):
        a, b = POINTS["precontact"], POINTS["contact"]
        p0, v0, _ = ctl.smooth_path(a, b, 10.0, 5.0, 10.0)
        p1, v1, done = ctl.smooth_path(a, b, 10.0, 5.0, 15.0)
        np.testing.assert_allclose((p0, p1), (a, b))
        np.testing.assert_allclose((v0, v1), (np.zeros(3), np.zeros(3)))
        self.assertTrue(done)
        # The peak speed of smoothstep is 1.5 times the mean.
        _, vm, _ = ctl.smooth_path(a, b, 10.0, 5.0, 12.5)
        self.assertAlmostEqual(np.linalg.norm(vm), 1.5 * np.linalg.norm(b - a) / 5.0, places=12)


class Metrics(unittest.TestCase):
    def test_distance_to_a_box_by_hand(self):
        lo, hi = np.array([-1.0, -1.0, -1.0]), np.array([1.0, 1.0, 1.0])
        p = np.array([[3.0, 0.0, 0.0], [2.0, 2.0, 0.0], [0.5, 0.0, 0.0], [2.0, 3.0, -3.0]])
        np.testing.assert_allclose(metrics.distance_to_box(p, lo, hi),
                                   [2.0, math.sqrt(2.0), 0.0, math.sqrt(1 + 4 + 4)])

    def test_separation_of_a_triangle_above_a_rotated_box(self):
        # A 10 m triangle in the plane z = -5 (above, z down) of L; the receiver's box
        # [-1, 1]^3 at the origin, yawed 90 deg: its top face is at z = -1, so the gap is 4 m;
        # the sampled surface (spacing 0.5 m) includes the triangle's vertices on the plane.
        tri = np.array([[[-5.0, -5.0, -5.0], [5.0, -5.0, -5.0], [0.0, 5.0, -5.0]]])
        pts = metrics.sample_triangles(tri, 0.5)
        sep = metrics.Separation(pts, [-1, -1, -1], [1, 1, 1])
        C_W_L = geo.euler_to_dcm(0.0, 0.0, math.pi / 2)
        self.assertAlmostEqual(sep(np.zeros(3), C_W_L), 4.0, places=9)
        # Moved 3 m up, the box's top is 1 m from the plane.
        self.assertAlmostEqual(sep(np.array([0.0, 0.0, -3.0]), C_W_L), 1.0, places=9)

    def test_sampling_covers_the_triangle_within_its_spacing(self):
        tri = np.array([[[0.0, 0.0, 0.0], [7.0, 0.0, 0.0], [0.0, 3.0, 0.0]]])
        pts = metrics.sample_triangles(tri, 0.5)
        rng = np.random.default_rng(1)
        u, v = rng.random(2000), rng.random(2000)
        flip = u + v > 1
        u[flip], v[flip] = 1 - u[flip], 1 - v[flip]
        q = np.outer(u, tri[0, 1]) + np.outer(v, tri[0, 2])
        d = np.sqrt(((q[:, None, :] - pts[None, :, :]) ** 2).sum(-1)).min(axis=1)
        self.assertLessEqual(d.max(), 0.5)

    def test_envelope_runs_and_exits(self):
        flags = [False, True, True, True, False, True, True, False]
        self.assertAlmostEqual(metrics.longest_run_s(flags, 0.1), 0.3)
        self.assertEqual(metrics.exits(flags), [4, 7])
        c = np.array([-40.0, 0.0, 8.0])
        self.assertTrue(metrics.in_envelope(c + [1.5, 0.0, 0.0], c, 1.524))
        self.assertFalse(metrics.in_envelope(c + [1.0, 1.0, 1.0], c, 1.524))  # 1.73 m


class ScenarioKeys(unittest.TestCase):
    def write(self, text):
        f = tempfile.NamedTemporaryFile("w", suffix=".yaml", dir=SCENARIOS, prefix=".test_",
                                        delete=False)
        f.write(text)
        f.close()
        self.addCleanup(os.unlink, f.name)
        return f.name

    def shipped(self):
        with open(os.path.join(SCENARIOS, "closed_loop_straight.yaml"), encoding="utf-8") as f:
            return f.read()

    def test_every_shipped_closed_loop_file_reads(self):
        names = [n for n in os.listdir(SCENARIOS) if n.startswith("closed_loop_")]
        self.assertGreaterEqual(len(names), 1)
        for n in names:
            c = config.read(os.path.join(SCENARIOS, n))
            self.assertEqual(c["closed_loop"]["name"], n[:-5])
            self.assertGreaterEqual(c["closed_loop"]["approaches"], 50)

    def error_of(self, text):
        path = self.write(text)
        with self.assertRaises(config.ConfigError) as e:
            config.read(path)
        return str(e.exception).replace(path, "FILE")

    def line_of(self, text, needle):
        return text.splitlines().index(next(l for l in text.splitlines() if needle in l)) + 1

    def test_unknown_key_names_file_line_and_key(self):
        t = self.shipped().replace("  hold_s: 15", "  hold_s: 15\n  hold_sec: 3")
        self.assertTrue(self.error_of(t).startswith(
            f"FILE:{self.line_of(t, 'hold_sec')}: approach.hold_sec: unknown key"))

    def test_bad_value_names_file_line_and_key(self):
        t = self.shipped().replace("rate_hz: 2", "rate_hz: -2")
        self.assertTrue(self.error_of(t).startswith(
            f"FILE:{self.line_of(t, 'rate_hz: -2')}: camera.rate_hz: must be in"))
        t = self.shipped().replace("turbulence: light", "turbulence: severe")
        self.assertIn("tanker.turbulence: must be one of none, light, moderate",
                      self.error_of(t))

    def test_missing_key_and_missing_base_scenario(self):
        t = self.shipped().replace("  safety_margin_m: 1.5\n", "")
        self.assertIn("metrics.safety_margin_m: missing", self.error_of(t))
        t = self.shipped().replace("base_scenario: precontact_nav_turbulence.yaml",
                                   "base_scenario: nowhere.yaml")
        self.assertIn(f"FILE:{self.line_of(t, 'nowhere')}: closed_loop.base_scenario: no such "
                      "file", self.error_of(t))


if __name__ == "__main__":
    unittest.main()
