"""The receiver's formation controller and the phase logic, fed by one relative state.

RelativeState is what the controller knows, made from a nav::Solution (the estimate) or,
for the control-limited baseline, from the truth - the same fields either way:
  r_L       the receptacle in the tanker frame L (x forward, y right, z down), m
  v_L       its velocity relative to L, in L, m/s
  rpy_W     the receiver's roll, pitch, yaw in NED; rpy_L the tanker's
  speed     the tanker's ground speed, m/s

Outer loop (per axis of L, PID on the receptacle's error to the reference point):
  x (along)  -> throttle about its trim
  y (across) -> bank about the tanker's bank
  z (down)   -> pitch attitude about the receiver's trim
Inner loop: attitude errors -> stick (the F-16's fly-by-wire turns stick into rate and g).
Signs (JSBSim): elevator + is stick forward (nose down), aileron + rolls right.
"""
import math
from dataclasses import dataclass

import numpy as np

from . import geo

G = 9.80665


@dataclass
class RelativeState:
    r_L: np.ndarray
    v_L: np.ndarray
    rpy_W: np.ndarray
    rpy_L: np.ndarray
    speed: float


def state_from_solution(sol, receptacle_W):
    """The RelativeState of a navigator solution (Navigator.solution()'s dict)."""
    C_L_W = np.asarray(sol["C_L_W"])
    C_L_n = np.asarray(sol["C_L_n"])
    C_W_L = C_L_W.T
    r_W = -C_W_L @ np.asarray(sol["p_LW_W_m"])
    r = r_W + C_W_L @ receptacle_W
    rpy_L = np.array(geo.dcm_to_euler(C_L_n))
    v_L_L = np.asarray(sol["v_L_L_m_per_s"])
    speed = float(np.linalg.norm(v_L_L))
    # The tanker turns at g tan(roll) / v about the local vertical (the filter's lead model):
    # the L-frame derivative of r leaves out that rotation.
    yaw_rate = G * math.tan(rpy_L[0]) / max(speed, 1.0)
    omega_L = C_L_n.T @ np.array([0.0, 0.0, yaw_rate])
    v = -C_W_L @ np.asarray(sol["v_LW_W_m_per_s"]) - np.cross(omega_L, r)
    rpy_W = np.array(geo.dcm_to_euler(C_L_n @ C_W_L))
    return RelativeState(r, v, rpy_W, rpy_L, speed)


@dataclass
class Gains:
    # Outer loops: per metre and metre per second of error, and per metre-second.
    kp_x: float = 0.05
    kd_x: float = 0.2
    ki_x: float = 0.004
    kp_y: float = 0.05       # rad of bank per m
    kd_y: float = 0.15
    ki_y: float = 0.001
    kp_z: float = 0.015      # rad of pitch per m (error down: pitch down)
    kd_z: float = 0.05
    ki_z: float = 0.003
    # Inner loops: stick per rad of attitude error.
    k_theta: float = 5.0
    k_phi: float = 2.0
    bank_limit_rad: float = 0.35     # about the tanker's bank
    pitch_limit_rad: float = 0.08    # about the trim
    throttle_limit: float = 0.35     # about the trim


class FormationController:
    def __init__(self, trim_throttle, trim_theta_rad, gains=None):
        self.g = gains or Gains()
        self.thr0 = trim_throttle
        self.theta0 = trim_theta_rad
        self.i = np.zeros(3)

    def update(self, s, ref_L, ref_v_L, dt_s):
        """Commands (aileron, elevator, rudder, throttle) to bring the receptacle to ref_L."""
        g = self.g
        e = ref_L - s.r_L
        de = ref_v_L - s.v_L
        self.i = np.clip(self.i + e * dt_s, -40.0, 40.0)
        # Along: behind the reference (e_x > 0) -> more throttle.
        thr = self.thr0 + np.clip(g.kp_x * e[0] + g.kd_x * de[0] + g.ki_x * self.i[0],
                                  -g.throttle_limit, g.throttle_limit)
        # Across: reference to the right (e_y > 0) -> bank right.
        phi_cmd = s.rpy_L[0] + np.clip(g.kp_y * e[1] + g.kd_y * de[1] + g.ki_y * self.i[1],
                                       -g.bank_limit_rad, g.bank_limit_rad)
        # Down: reference below (e_z > 0) -> pitch down.
        theta_cmd = self.theta0 - np.clip(g.kp_z * e[2] + g.kd_z * de[2] + g.ki_z * self.i[2],
                                          -g.pitch_limit_rad, g.pitch_limit_rad)
        # Heading follows the tanker's through the across loop; rudder left to the FCS.
        elevator = g.k_theta * (s.rpy_W[1] - theta_cmd)  # nose below the command: pull (-)
        aileron = g.k_phi * geo.wrap_pi(phi_cmd - s.rpy_W[0])
        return float(aileron), float(elevator), 0.0, float(thr)


# ---- phases -----------------------------------------------------------------------------

OBSERVATION, TO_PRECONTACT, PRECONTACT, TO_CONTACT, HOLD, DISCONNECT, DONE = (
    "observation", "to_precontact", "precontact", "to_contact", "hold", "disconnect", "done")
PHASES = [OBSERVATION, TO_PRECONTACT, PRECONTACT, TO_CONTACT, HOLD, DISCONNECT, DONE]


def smooth_path(a, b, t0, duration, t):
    """Point and velocity along a -> b with the smoothstep 3 tau^2 - 2 tau^3 (rest to rest)."""
    tau = min(max((t - t0) / duration, 0.0), 1.0)
    s = 3 * tau**2 - 2 * tau**3
    ds = (6 * tau - 6 * tau**2) / duration if 0.0 < tau < 1.0 else 0.0
    return a + s * (b - a), ds * (b - a), tau >= 1.0


class PhaseLogic:
    """observation -> pre-contact -> contact -> hold -> disconnect -> pre-contact, the changes
    gated by health: gate(phase) says whether the navigator's state allows flying `phase`
    (vision good and the protection level under that phase's alert limit). A gate that
    closes on the way in or in contact aborts to pre-contact (counted); the approach is tried
    again while time is left."""

    def __init__(self, points, cfg):
        self.p = points  # observation, precontact, contact (receptacle in L)
        self.c = cfg
        self.phase = OBSERVATION
        self.t_phase = 0.0
        self.leg = None  # (from, to, t0, duration)
        self.aborts = 0
        self.stable_since = None
        self.completed = False
        self.closed_since = None

    def _go(self, phase, t, start=None, end=None, speed=None):
        self.phase, self.t_phase = phase, t
        self.closed_since = None
        if start is not None:
            d = float(np.linalg.norm(end - start))
            self.leg = (start, end, t, max(d / speed, 1.0))

    def reference(self, t):
        if self.phase in (TO_PRECONTACT, TO_CONTACT, DISCONNECT):
            a, b, t0, dur = self.leg
            return smooth_path(a, b, t0, dur, t)[:2]
        point = {OBSERVATION: self.p["observation"], PRECONTACT: self.p["precontact"],
                 HOLD: self.p["contact"], DONE: self.p["precontact"]}[self.phase]
        return point, np.zeros(3)

    def wants_frames(self):
        """Whether frames go to the navigator now: always, or (frames_from: precontact) from
        the pre-contact station on, the image update's own cases in the thesis."""
        if self.c["frames_from"] == "observation":
            return True
        return self.phase not in (OBSERVATION, TO_PRECONTACT)

    def nav_phase(self):
        return "contact" if self.phase in (TO_CONTACT, HOLD) else "precontact"

    def _closed(self, t, ok):
        """Whether the contact gate has stayed closed for abort_after_s (a persistence test:
        one epoch of a level over its limit does not abort)."""
        if ok:
            self.closed_since = None
            return False
        if self.closed_since is None:
            self.closed_since = t
        return t - self.closed_since >= self.c["abort_after_s"]

    def step(self, t, r_est, gate):
        """Advance on the estimated receptacle r_est; gate(name) -> bool."""
        c, p = self.c, self.p
        ph = self.phase
        if ph == OBSERVATION:
            if t - self.t_phase >= c["observation_dwell_s"] and gate("observation"):
                self._go(TO_PRECONTACT, t, r_est.copy(), p["precontact"], c["join_speed_m_per_s"])
        elif ph == TO_PRECONTACT:
            if smooth_path(*self.leg, t)[2]:
                self._go(PRECONTACT, t)
                self.stable_since = None
        elif ph == PRECONTACT:
            near = np.linalg.norm(r_est - p["precontact"]) <= c["precontact_tolerance_m"]
            self.stable_since = (self.stable_since if self.stable_since is not None else t) \
                if near else None
            if (self.stable_since is not None and t - self.stable_since >= c["precontact_dwell_s"]
                    and gate("contact")):
                self._go(TO_CONTACT, t, p["precontact"], p["contact"], c["closure_m_per_s"])
        elif ph == TO_CONTACT:
            if self._closed(t, gate("contact")):
                self.aborts += 1
                self._go(DISCONNECT, t, r_est.copy(), p["precontact"], c["disconnect_m_per_s"])
            elif smooth_path(*self.leg, t)[2]:
                self._go(HOLD, t)
        elif ph == HOLD:
            if self._closed(t, gate("contact")):
                self.aborts += 1
                self._go(DISCONNECT, t, r_est.copy(), p["precontact"], c["disconnect_m_per_s"])
            elif t - self.t_phase >= c["hold_s"]:
                self.completed = True
                self._go(DISCONNECT, t, p["contact"], p["precontact"], c["disconnect_m_per_s"])
        elif ph == DISCONNECT:
            if smooth_path(*self.leg, t)[2]:
                if self.completed:
                    self._go(DONE, t)
                else:
                    self._go(PRECONTACT, t)
                    self.stable_since = None
        return self.phase
