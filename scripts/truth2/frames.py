"""Rotations and Earth frames (SI; C_a_b maps vectors of frame a into frame b)."""
import numpy as np

WGS84_A_M = 6378137.0
WGS84_F = 1.0 / 298.257223563
WGS84_E2 = WGS84_F * (2.0 - WGS84_F)


def quat_wxyz_to_dcm(q):
    """The DCM of a Hamilton unit quaternion (w, x, y, z), the EuRoC q_RS: body -> reference."""
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def dcm_to_quat_wxyz(C):
    """Inverse of quat_wxyz_to_dcm (w >= 0), by Shepperd's method."""
    C = np.asarray(C, dtype=float)
    t = np.trace(C)
    m = max(t, C[0, 0], C[1, 1], C[2, 2])
    if m == t:
        w = 0.5 * np.sqrt(1 + t)
        q = [w, (C[2, 1] - C[1, 2]) / (4 * w), (C[0, 2] - C[2, 0]) / (4 * w),
             (C[1, 0] - C[0, 1]) / (4 * w)]
    elif m == C[0, 0]:
        x = 0.5 * np.sqrt(1 + 2 * C[0, 0] - t)
        q = [(C[2, 1] - C[1, 2]) / (4 * x), x, (C[0, 1] + C[1, 0]) / (4 * x),
             (C[0, 2] + C[2, 0]) / (4 * x)]
    elif m == C[1, 1]:
        y = 0.5 * np.sqrt(1 + 2 * C[1, 1] - t)
        q = [(C[0, 2] - C[2, 0]) / (4 * y), (C[0, 1] + C[1, 0]) / (4 * y), y,
             (C[1, 2] + C[2, 1]) / (4 * y)]
    else:
        z = 0.5 * np.sqrt(1 + 2 * C[2, 2] - t)
        q = [(C[1, 0] - C[0, 1]) / (4 * z), (C[0, 2] + C[2, 0]) / (4 * z),
             (C[1, 2] + C[2, 1]) / (4 * z), z]
    q = np.array(q)
    return q if q[0] >= 0 else -q


def rotvec_to_dcm(phi):
    """exp of the skew matrix of a rotation vector (Rodrigues)."""
    phi = np.asarray(phi, dtype=float)
    a = np.linalg.norm(phi)
    K = np.array([[0, -phi[2], phi[1]], [phi[2], 0, -phi[0]], [-phi[1], phi[0], 0]])
    if a < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(a) / a * K + (1 - np.cos(a)) / (a * a) * K @ K


def slerp_dcm(C0, C1, f):
    """The rotation a fraction f of the way from C0 to C1."""
    R = C0.T @ C1
    q = dcm_to_quat_wxyz(R)
    s = np.linalg.norm(q[1:])
    angle = 2 * np.arctan2(s, q[0])
    axis = q[1:] / s if s > 1e-15 else np.zeros(3)
    return C0 @ rotvec_to_dcm(axis * angle * f)


def ecef_to_lat_lon_alt(p_e):
    """Geodetic latitude, longitude (rad) and height (m) of an ECEF point (Bowring, iterated)."""
    x, y, z = p_e
    lon = np.arctan2(y, x)
    r = np.hypot(x, y)
    lat = np.arctan2(z, r * (1 - WGS84_E2))
    for _ in range(6):
        n = WGS84_A_M / np.sqrt(1 - WGS84_E2 * np.sin(lat) ** 2)
        alt = r / np.cos(lat) - n
        lat = np.arctan2(z, r * (1 - WGS84_E2 * n / (n + alt)))
    n = WGS84_A_M / np.sqrt(1 - WGS84_E2 * np.sin(lat) ** 2)
    return lat, lon, r / np.cos(lat) - n


def C_e_n(lat_rad, lon_rad):
    """ECEF -> local north-east-down: its rows are the N, E and D axes in ECEF."""
    sl, cl = np.sin(lat_rad), np.cos(lat_rad)
    so, co = np.sin(lon_rad), np.cos(lon_rad)
    return np.array([[-sl * co, -sl * so, cl], [-so, co, 0.0], [-cl * co, -cl * so, -sl]])


def rotate(C, v):
    """C applied to every row vector of v (..., 3) (einsum: BLAS's matmul is slow for an
    inner dimension of 3)."""
    return np.einsum("ij,...j->...i", C, v)
