"""One closed-loop approach: two JSBSim aircraft, the truth pipeline's frames, the navigator in
its threaded mode, and the receiver flown by the formation controller on one of three feeds:
  prenav  the navigator's solution (IMU and frames): what the issue measures
  truth   the true relative state (the control-limited ideal)
  ins     the navigator's solution without frames, the health gates bypassed (what flying
          the same approach without vision does)
"""
import math

import numpy as np

from . import controller as ctl
from . import fdm, geo, metrics

EARTH_A_M = 6378137.0
EARTH_E2 = 6.69437999014e-3


def truth_solution(w, t, cg_L):
    """A navigator-like solution dict of the true relative state (receiver w, tanker t)."""
    C_L_e = t["C_b_e"]
    p_L_e = t["p_e_m"] - C_L_e @ cg_L
    v_L_e = t["v_e_m_per_s"] + C_L_e @ np.cross(t["omega_ib_b"], -cg_L)
    C_W_e = w["C_b_e"]
    return {
        "p_LW_W_m": C_W_e.T @ (p_L_e - w["p_e_m"]), "C_L_W": C_W_e.T @ C_L_e,
        "C_L_n": w["C_n_e"].T @ C_L_e, "v_LW_W_m_per_s": C_W_e.T @ (v_L_e - w["v_e_m_per_s"]),
        "v_L_L_m_per_s": C_L_e.T @ v_L_e, "p_L_e_m": p_L_e, "v_L_e_m_per_s": v_L_e,
    }


def lead_frame(t, C_L_B):
    """The tanker's truth in its frame L: the FDM's body axes B turned by C_L_B (L -> B)."""
    out = dict(t)
    out["C_b_e"] = t["C_b_e"] @ C_L_B
    out["C_b_n"] = t["C_b_n"] @ C_L_B
    out["rpy_rad"] = np.array(geo.dcm_to_euler(out["C_b_n"]))
    out["omega_ib_b"] = C_L_B.T @ t["omega_ib_b"]
    return out


# The fault-free (H0) radial level: K0 sigma per axis at the default integrity risk, 1e-7 split
# as filter/protection.hpp splits it (half to H0, over six axes: K0 = 5.76), root sum of squares.
K0_FAULT_FREE = 5.76


def level(sol, which):
    """The radial bound a gate holds to the alert limit: the navigator's protection level
    (H0 and the fault hypotheses), or its fault-free part alone, K0 sqrt(trace P_pos)."""
    if which == "protection_level":
        return float(sol["integrity"]["pl_radial_m"])
    return K0_FAULT_FREE * math.sqrt(max(float(np.trace(np.asarray(sol["cov_W"])[:3, :3])), 0.0))


def _offset_lla(lat, lon, alt, d_n):
    """(lat, lon, alt) moved by a small NED offset (curvature radii of WGS-84)."""
    s2 = math.sin(lat) ** 2
    rn = EARTH_A_M / math.sqrt(1 - EARTH_E2 * s2)
    rm = rn * (1 - EARTH_E2) / (1 - EARTH_E2 * s2)
    return (lat + d_n[0] / (rm + alt), lon + d_n[1] / ((rn + alt) * math.cos(lat)), alt - d_n[2])


def initial_state(w, t, sol, rng, sigma_m, sigma_rad, P0):
    """The navigator's initial state, a hand-off before the GPS is lost: the receiver's INS
    aligned on the truth (its position, velocity and attitude known to 0.1 m, 0.05 m/s and
    0.05 deg, the scenario's bias sigmas), the tanker off its truth by a draw of N(0, sigma)
    per NED axis and per Euler angle, with the covariance of exactly that (P0's lead velocity
    block kept). Only the relative state matters to a relative navigator: the receiver's own
    absolute error is left out of both the draw and P0."""
    C_L_nL = t["C_n_e"].T @ t["C_b_e"]  # the tanker's NED (its reference point is 19 m away:
    rpy = np.array(geo.dcm_to_euler(C_L_nL)) + sigma_rad * rng.standard_normal(3)  # 3 urad)
    p_L = sol["p_L_e_m"] + t["C_n_e"] @ (sigma_m * rng.standard_normal(3))
    P = np.array(P0, dtype=float)
    wing = [0.1**2] * 3 + [0.05**2] * 3 + [math.radians(0.05) ** 2] * 3
    lead = {15: sigma_m**2, 21: sigma_rad**2}
    for k in range(9):
        P[k, :] = P[:, k] = 0.0
        P[k, k] = wing[k]
    for first, var in lead.items():
        for k in range(first, first + 3):
            P[k, :] = P[:, k] = 0.0
            P[k, k] = var
    return {
        "t_s": w["t_s"], "wing_C_b_e": w["C_b_e"], "wing_v_eb_e_m_per_s": w["v_e_m_per_s"],
        "wing_p_eb_e_m": w["p_e_m"], "lead_p_L_e_m": p_L, "lead_v_L_L_m_per_s": sol["v_L_L_m_per_s"],
        "lead_rpy_rad": rpy, "covariance": P,
    }


def run(cfg, rig, prenav_mod, mode, seed, log_hz=10.0, fly_on_truth=False, ideal_imu=False):
    """One approach; returns its log (dict of arrays). Diagnostics: fly_on_truth flies the
    truth-fed controller while the navigator runs beside it (its errors open loop);
    ideal_imu feeds the navigator the FDM's increments without the IMU error model."""
    tk, rc, cam, ap, me = (cfg[k] for k in ("tanker", "receiver", "camera", "approach", "metrics"))
    info = rig.info
    dt = info["imu_interval_s"]
    cg_L = np.array(tk["cg_L_m"], dtype=float)
    rec_W = np.asarray(info["receptacle_W_m"])
    lat, lon = math.radians(tk["lat_deg"]), math.radians(tk["lon_deg"])
    heading = math.radians(tk["heading_deg"])
    ss = np.random.SeedSequence(seed)
    s_tank, s_recv, s_rig, s_init = (int(x) for x in ss.generate_state(4))
    tanker = fdm.Aircraft(tk["aircraft"], dt, lat, lon, tk["alt_m"], tk["speed_m_per_s"], heading,
                          tk["turbulence"], s_tank)
    pilot = fdm.TankerAutopilot(tanker, tk["alt_m"], tk["speed_m_per_s"], heading,
                                math.radians(tk["turn_rate_deg_per_s"]), tk["turn_start_s"])
    T_raw = tanker.truth()
    # L is the FDM's body frame B turned by its trim attitude (level at trim): the airframe the
    # camera sees flies at the zero mean roll and pitch of the filter's lead model (3.12).
    C_L_B = T_raw["C_b_n"].T @ geo.euler_to_dcm(0.0, 0.0, T_raw["rpy_rad"][2])
    T = lead_frame(T_raw, C_L_B)
    nozzle = np.asarray(info["nozzle_L_m"])
    points = {"observation": nozzle + np.asarray(ap["observation_from_nozzle_L_m"]),
              "precontact": np.asarray(info["precontact_receptacle_L_m"]),
              "contact": np.asarray(info["contact_receptacle_L_m"])}
    d_L = points["observation"] - rec_W - cg_L  # receiver CG from the tanker's, in L
    rlat, rlon, ralt = _offset_lla(lat, lon, tk["alt_m"], T["C_b_n"] @ d_L)
    recv = fdm.Aircraft(rc["aircraft"], dt, rlat, rlon, ralt, tk["speed_m_per_s"], heading,
                        tk["turbulence"], s_recv)
    W = recv.truth()
    rig.start_run(s_rig, 0.0)
    nav = None
    if mode != "truth":
        sol0 = truth_solution(W, T, cg_L)
        x0 = initial_state(W, T, sol0, np.random.default_rng(s_init), ap["initial_error_sigma_m"],
                           math.radians(ap["initial_error_sigma_deg"]), info["initial_covariance"])
        nav = prenav_mod.Navigator.for_scenario(cfg["closed_loop"]["base_scenario"], x0, "thread")
    control = ctl.FormationController(recv.trim["throttle"], recv.trim["theta_rad"])
    phases = ctl.PhaseLogic(points, ap)
    sep = metrics.Separation(rig_points(rig, me), rc["box_min_W_m"], rc["box_max_W_m"])
    ctl_every = max(1, int(round(1.0 / (ap["controller_rate_hz"] * dt))))
    cam_every = int(round(1.0 / (cam["rate_hz"] * dt)))
    log_every = int(round(1.0 / (log_hz * dt)))
    pending = []  # (feed time, capture time, frame)
    flush_at = []
    hist = [W, W, W]
    log = {k: [] for k in ("t", "phase", "r_true", "r_est", "sep", "pl", "vision", "cmd", "alert", "pl0")}
    cmd = (0.0, recv.trim["elevator"], 0.0, recv.trim["throttle"])
    steps = int(round(cfg["closed_loop"]["duration_s"] / dt))
    # The navigator's alert limits (nav::AlertLimits: 3 m at pre-contact, the 5 ft envelope in
    # contact) and, for the join from observation, the clearance the observation point keeps.
    alert_limits = {"observation": ap["join_alert_limit_m"], "precontact": 3.0, "contact": 1.5}
    sol = None
    for k in range(steps):
        t = k * dt
        if k % ctl_every == 0:
            truth_sol = truth_solution(W, T, cg_L)
            if mode == "truth":
                sol = truth_sol
            else:
                sol = nav.solution()
            s = ctl.state_from_solution(truth_sol if fly_on_truth else sol, rec_W)

            def gate(name, sol=sol):
                if mode != "prenav":
                    return True
                h = sol["health"]
                return (h["vision_ok"] and not h["reacquiring"]
                        and level(sol, ap["gate"]) < alert_limits[name])

            phases.step(t, s.r_L, gate)
            if nav is not None:
                nav.set_phase(phases.nav_phase())
            ref, ref_v = phases.reference(t)
            cmd = control.update(s, ref, ref_v, ctl_every * dt)
            recv.controls(*cmd)
            pilot.update(T_raw, ctl_every * dt)
        if k % log_every == 0:
            ts = truth_sol if k % ctl_every == 0 else truth_solution(W, T, cg_L)
            st = ctl.state_from_solution(ts, rec_W)
            C_W_L = ts["C_L_W"].T
            r_W_L = -C_W_L @ ts["p_LW_W_m"]
            log["t"].append(t)
            log["phase"].append(phases.phase)
            log["r_true"].append(st.r_L)
            log["r_est"].append(ctl.state_from_solution(sol, rec_W).r_L)
            log["sep"].append(sep(r_W_L, C_W_L))
            log["pl"].append(level(sol, "protection_level") if mode != "truth" else 0.0)
            log["pl0"].append(level(sol, "fault_free") if mode != "truth" else 0.0)
            log["vision"].append(bool(sol["health"]["vision_ok"]) if mode != "truth" else True)
            log["alert"].append(bool(sol["integrity"]["alert"]) if mode != "truth" else False)
            log["cmd"].append(cmd)
        tanker.step()
        recv.step()
        T_raw, W = tanker.truth(), recv.truth()
        T = lead_frame(T_raw, C_L_B)
        hist = [hist[1], hist[2], W]
        if nav is None:
            continue
        dtheta, dv = fdm.imu_increments(hist, dt)
        if not ideal_imu:
            dtheta, dv = rig.corrupt_imu(W["t_s"], dt, dtheta, dv)
        nav.feed_imu(W["t_s"], dt, dtheta, dv)
        if mode == "prenav" and (k + 1) % cam_every == 0 and phases.wants_frames():
            tsol = truth_solution(W, T, cg_L)
            frame = rig.frame(W["t_s"], W["C_b_e"], W["p_e_m"], W["v_e_m_per_s"],
                              T["C_b_e"], tsol["p_L_e_m"], tsol["v_L_e_m_per_s"])
            pending.append((W["t_s"] + cam["transport_delay_s"], W["t_s"], frame))
        while pending and pending[0][0] <= W["t_s"] + 1e-9:
            _, t_cap, frame = pending.pop(0)
            nav.feed_frame(t_cap, frame)
            flush_at.append(W["t_s"] + cam["processing_s"])
        while flush_at and flush_at[0] <= W["t_s"] + 1e-9:
            flush_at.pop(0)
            nav.flush()
    out = {k: np.array(v) for k, v in log.items()}
    out["aborts"] = phases.aborts
    out["completed"] = phases.completed
    out["dt_log"] = 1.0 / log_hz
    if nav is not None:
        nav.flush()
    return out


_POINTS = {}


def rig_points(rig, me):
    key = (id(rig), me["separation_spacing_m"], tuple(me["separation_exclude"]))
    if key not in _POINTS:
        tri = rig.triangles_L(me["separation_exclude"])
        _POINTS[key] = metrics.sample_triangles(tri, me["separation_spacing_m"])
    return _POINTS[key]
