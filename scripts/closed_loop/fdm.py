"""The two aircraft, flown by JSBSim (PyPI `jsbsim`, whose wheel ships the aircraft data).

Truth comes from the FDM alone: position in ECEF, attitude from JSBSim's Euler angles in its
local geodetic NED frame, velocity over ground in NED, body rates relative to inertial space
and the specific force at the centre of gravity (the non-gravitational forces over the mass),
which is where the receiver's IMU sits (the origin of its body frame W).
"""
import math

import jsbsim
import numpy as np

from . import geo

# Turbulence through JSBSim's atmosphere: its MIL-F-8785C (Dryden) model and its probability-of-
# exceedance row (3: 1e-2, "light"; 4: 1e-3, "moderate"; rows 1-2 are calm above 12,000 ft).
_SEVERITY = {"none": 0, "light": 3, "moderate": 4}


class Aircraft:
    """One JSBSim aircraft, trimmed in straight and level flight at the given state."""

    def __init__(self, model, dt_s, lat_rad, lon_rad, alt_m, speed_m_per_s, heading_rad,
                 turbulence="none", seed=0):
        f = jsbsim.FGFDMExec(None)
        f.set_debug_level(0)
        if not f.load_model(model):
            raise ValueError(f"JSBSim has no aircraft '{model}'")
        f.set_dt(dt_s)
        f["ic/lat-geod-rad"] = lat_rad
        f["ic/long-gc-rad"] = lon_rad
        f["ic/h-sl-ft"] = alt_m / geo.FT_M
        f["ic/vt-fps"] = speed_m_per_s / geo.FT_M
        f["ic/psi-true-rad"] = heading_rad
        f["ic/gamma-deg"] = 0.0
        f["simulation/randomseed"] = int(seed) % 2147483647
        f.run_ic()
        f["propulsion/set-running"] = -1
        f.do_trim(1)  # full longitudinal trim, wings level
        severity = _SEVERITY[turbulence]
        if severity > 0:
            f["atmosphere/turb-type"] = 3  # Milspec Dryden
            f["atmosphere/turbulence/milspec/windspeed_at_20ft_AGL-fps"] = 25.0  # 15 kt
            f["atmosphere/turbulence/milspec/severity"] = severity
        self.fdm = f
        self.dt_s = dt_s
        self.trim = {
            "throttle": f["fcs/throttle-cmd-norm"],
            "elevator": f["fcs/elevator-cmd-norm"],
            "pitch_trim": f["fcs/pitch-trim-cmd-norm"],
            "theta_rad": f["attitude/theta-rad"],
        }
        self.n_engines = _engine_count(f)
        self._prev = None  # rates and specific force at the previous two steps (AB2 increments)

    @property
    def t_s(self):
        return self.fdm["simulation/sim-time-sec"]

    def controls(self, aileron=0.0, elevator=0.0, rudder=0.0, throttle=None):
        """Normalised stick, pedal and throttle (JSBSim's signs: elevator + is stick forward)."""
        f = self.fdm
        f["fcs/aileron-cmd-norm"] = max(-1.0, min(1.0, aileron))
        f["fcs/elevator-cmd-norm"] = max(-1.0, min(1.0, elevator))
        f["fcs/rudder-cmd-norm"] = max(-1.0, min(1.0, rudder))
        if throttle is not None:
            for e in range(self.n_engines):
                f[f"fcs/throttle-cmd-norm[{e}]"] = max(0.0, min(1.0, throttle))

    def step(self):
        self.fdm.run()

    def truth(self):
        """The state now: t_s, C_b_e, p_e_m, v_e_m_per_s, C_b_n, rpy_rad, lat/lon, omega, f."""
        f = self.fdm
        lat, lon = f["position/lat-geod-rad"], f["position/long-gc-rad"]
        C_n_e = geo.C_n_e(lat, lon)
        rpy = (f["attitude/phi-rad"], f["attitude/theta-rad"], f["attitude/psi-rad"])
        C_b_n = geo.euler_to_dcm(*rpy)
        v_n = geo.FT_M * np.array(
            [f["velocities/v-north-fps"], f["velocities/v-east-fps"], f["velocities/v-down-fps"]])
        p_e = geo.FT_M * np.array(
            [f["position/ecef-x-ft"], f["position/ecef-y-ft"], f["position/ecef-z-ft"]])
        omega = np.array([f["velocities/pi-rad_sec"], f["velocities/qi-rad_sec"],
                          f["velocities/ri-rad_sec"]])
        mass_kg = f["inertia/mass-slugs"] * geo.SLUG_KG
        force = geo.LBF_N * np.array(
            [f["forces/fbx-total-lbs"], f["forces/fby-total-lbs"], f["forces/fbz-total-lbs"]])
        return {
            "t_s": f["simulation/sim-time-sec"], "lat_rad": lat, "lon_rad": lon,
            "C_n_e": C_n_e, "C_b_n": C_b_n, "C_b_e": C_n_e @ C_b_n, "rpy_rad": np.array(rpy),
            "p_e_m": p_e, "v_n_m_per_s": v_n, "v_e_m_per_s": C_n_e @ v_n,
            "omega_ib_b": omega, "f_ib_b": force / mass_kg,
            "speed_m_per_s": f["velocities/vt-fps"] * geo.FT_M,
        }


def _engine_count(f):
    n = 0
    while n < 8:
        try:
            f[f"propulsion/engine[{n}]/thrust-lbs"]
        except Exception:  # noqa: BLE001 - JSBSim raises a plain error for a missing property
            break
        n += 1
    return max(n, 1)


def imu_increments(history, dt_s):
    """The ideal increments over the last step from the rates and specific force of the last
    two samples before it (history[-2], history[-3]): the second-order Adams-Bashforth sum
    JSBSim integrates its rates and velocities with, so the INS integrates the same motion."""
    a, b = history[-2], history[-3]
    dtheta = dt_s * (1.5 * a["omega_ib_b"] - 0.5 * b["omega_ib_b"])
    dv = dt_s * (1.5 * a["f_ib_b"] - 0.5 * b["f_ib_b"])
    return dtheta, dv


class TankerAutopilot:
    """Altitude, heading (or turn rate) and speed hold for the tanker: PID loops on JSBSim's
    normalised controls, gains for a heavy transport at 150-200 m/s."""

    def __init__(self, aircraft, alt_m, speed_m_per_s, heading_rad, turn_rate_rad_per_s=0.0,
                 turn_start_s=0.0):
        self.ac = aircraft
        self.alt_m, self.speed = alt_m, speed_m_per_s
        self.heading = heading_rad
        self.turn_rate = turn_rate_rad_per_s
        self.turn_start_s = turn_start_s
        self.i_alt = 0.0
        self.i_speed = 0.0

    def bank_for_turn(self):
        return math.atan(self.speed * self.turn_rate / 9.80665)

    def update(self, truth, dt_s):
        t = truth["t_s"]
        roll, pitch, yaw = truth["rpy_rad"]
        omega = truth["omega_ib_b"]
        alt = -0.0 + self.ac.fdm["position/h-sl-ft"] * geo.FT_M
        climb = -truth["v_n_m_per_s"][2]
        # Altitude -> pitch attitude -> elevator.
        e_alt = self.alt_m - alt
        self.i_alt = max(-0.05, min(0.05, self.i_alt + 2e-4 * e_alt * dt_s))
        theta_cmd = self.ac.trim["theta_rad"] + self.i_alt + max(
            -0.05, min(0.05, 0.002 * e_alt - 0.01 * climb))
        elevator = self.ac.trim["elevator"] + 4.0 * (pitch - theta_cmd) + 2.0 * omega[1]
        # Heading (or the turn) -> bank -> aileron.
        if self.turn_rate != 0.0 and t >= self.turn_start_s:
            phi_cmd = self.bank_for_turn()
        else:
            phi_cmd = max(-0.35, min(0.35, 1.5 * geo.wrap_pi(self.heading - yaw)))
        aileron = 2.0 * (phi_cmd - roll) - 1.0 * omega[0]
        # Speed -> throttle.
        e_v = self.speed - truth["speed_m_per_s"]
        self.i_speed = max(-0.3, min(0.3, self.i_speed + 0.01 * e_v * dt_s))
        throttle = self.ac.trim["throttle"] + 0.05 * e_v + self.i_speed
        self.ac.controls(aileron=aileron, elevator=elevator, rudder=0.0, throttle=throttle)
