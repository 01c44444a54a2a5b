"""Frames for the closed loop (README's conventions): NED <-> ECEF and 3-2-1 Euler angles.

C_a_b maps frame a to frame b (r_b = C_a_b r_a); n is the local geodetic NED frame.
"""
import math

import numpy as np

FT_M = 0.3048  # JSBSim's lengths are feet: exact by definition
SLUG_KG = 14.593902937206364  # 1 slug = 1 lbf s^2 / ft
LBF_N = 4.4482216152605  # exact


def C_n_e(lat_rad, lon_rad):
    """NED at (lat, lon) -> ECEF."""
    sl, cl = math.sin(lat_rad), math.cos(lat_rad)
    so, co = math.sin(lon_rad), math.cos(lon_rad)
    return np.array([[-sl * co, -so, -cl * co], [-sl * so, co, -cl * so], [cl, 0.0, -sl]])


def euler_to_dcm(roll_rad, pitch_rad, yaw_rad):
    """C_b_n = Rz(yaw) Ry(pitch) Rx(roll)."""
    cr, sr = math.cos(roll_rad), math.sin(roll_rad)
    cp, sp = math.cos(pitch_rad), math.sin(pitch_rad)
    cy, sy = math.cos(yaw_rad), math.sin(yaw_rad)
    rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    return rz @ ry @ rx


def dcm_to_euler(C_b_n):
    """(roll, pitch, yaw) of C_b_n (inverse of euler_to_dcm away from pitch +-90 deg)."""
    roll = math.atan2(C_b_n[2, 1], C_b_n[2, 2])
    pitch = -math.asin(max(-1.0, min(1.0, C_b_n[2, 0])))
    yaw = math.atan2(C_b_n[1, 0], C_b_n[0, 0])
    return roll, pitch, yaw


def wrap_pi(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi
