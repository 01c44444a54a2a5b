"""The recorded ASL/EuRoC dataset (prenav_sim --write-dataset, README "Datasets") read
from its own files, and the re-rendered copy written beside it. Nothing here reads prenav's
code: the layout is the documented one."""
import os
import shutil

import numpy as np
import yaml

from . import frames
from .lens import Lens


class DatasetError(Exception):
    """Bad input: the message names the file (and line or key)."""


def _yaml(path):
    try:
        with open(path) as f:
            return yaml.safe_load(f)
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e.strerror}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = f":{mark.line + 1}" if mark is not None else ""
        raise DatasetError(f"{path}{line}: not YAML: {e}") from None


def _key(doc, key, path):
    if not isinstance(doc, dict) or key not in doc:
        raise DatasetError(f"{path}: {key}: missing")
    return doc[key]


def _numbers(doc, key, path, count):
    v = _key(doc, key, path)
    try:
        a = np.asarray(v, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise DatasetError(f"{path}: {key}: must be {count} numbers") from None
    if a.size != count or not np.all(np.isfinite(a)):
        raise DatasetError(f"{path}: {key}: must be {count} finite numbers")
    return a


def read_camera(root):
    """The calibrated camera of cam0/sensor.yaml: its lens and its mount (p_W = R p_c + t)."""
    path = os.path.join(root, "cam0", "sensor.yaml")
    doc = _yaml(path)
    fx, fy, cx, cy = _numbers(doc, "intrinsics", path, 4)
    w, h = (int(x) for x in _numbers(doc, "resolution", path, 2))
    model = str(doc.get("distortion_model", "none")).lower()
    k = np.zeros(4)
    if model in ("radtan", "radial-tangential", "pinhole-radtan"):
        k = _numbers(doc, "distortion_coefficients", path, 4)
    elif model not in ("none", ""):
        raise DatasetError(f"{path}: distortion_model: '{model}' is not radtan or none")
    T = _numbers(_key(doc, "T_BS", path), "data", path + ": T_BS", 16).reshape(4, 4)
    lens = Lens(fx, fy, cx, cy, w, h, *k)
    return lens, T[:3, :3], T[:3, 3]


def _read_csv(path, columns):
    rows = []
    try:
        with open(path) as f:
            for n, line in enumerate(f, 1):
                if not line.strip() or line.startswith("#"):
                    continue
                parts = line.strip().split(",")
                if len(parts) != columns:
                    raise DatasetError(f"{path}:{n}: {len(parts)} columns, expected {columns}")
                rows.append((n, parts))
    except OSError as e:
        raise DatasetError(f"{path}: cannot read: {e.strerror}") from None
    if not rows:
        raise DatasetError(f"{path}: no records")
    return rows


def _truth(path):
    t, data = [], []
    for n, parts in _read_csv(path, 17):
        try:
            t.append(int(parts[0]))
            data.append([float(x) for x in parts[1:]])
        except ValueError:
            raise DatasetError(f"{path}:{n}: not a number") from None
        if not np.all(np.isfinite(data[-1])):
            raise DatasetError(f"{path}:{n}: not finite")
        if len(t) > 1 and t[-1] <= t[-2]:
            raise DatasetError(f"{path}:{n}: timestamp not increasing")
    return np.array(t, dtype=np.int64), np.array(data)


class Truth:
    """Wing and lead truth (ECEF position, body -> ECEF attitude), interpolated in time."""

    def __init__(self, root):
        self.t_ns, self.wing = _truth(os.path.join(root, "state_groundtruth_estimate0", "data.csv"))
        t_lead, self.lead = _truth(os.path.join(root, "leader_groundtruth0", "data.csv"))
        if not np.array_equal(t_lead, self.t_ns):
            raise DatasetError(f"{os.path.join(root, 'leader_groundtruth0', 'data.csv')}: its "
                               "timestamps are not the wing truth's")

    def at(self, t_s):
        """(p_W_e, C_W_e, p_L_e, C_L_e) at t_s: position from the nearest record moved by its
        velocity (the truth is recorded at the frame epochs, so t_s is within a few ms of
        one: the camera's time offset), attitude slerped between the neighbouring records."""
        t = self.t_ns * 1e-9
        if t_s < t[0] - 0.5 or t_s > t[-1] + 0.5:
            raise DatasetError(f"no truth at t = {t_s:.6f} s (truth spans {t[0]:.3f}..{t[-1]:.3f} s)")
        n = int(np.argmin(np.abs(t - t_s)))
        k = int(np.clip(np.searchsorted(t, t_s) - 1, 0, len(t) - 2))
        f = float(np.clip((t_s - t[k]) / (t[k + 1] - t[k]), 0.0, 1.0))
        out = []
        for body in (self.wing, self.lead):
            p = body[n, 0:3] + body[n, 7:10] * (t_s - t[n])
            C = frames.slerp_dcm(frames.quat_wxyz_to_dcm(body[k, 3:7]),
                                 frames.quat_wxyz_to_dcm(body[k + 1, 3:7]), f)
            out += [p, C]
        return tuple(out)


def read_frames(root):
    """cam0/data.csv: (timestamp ns, file name) of every frame, in order."""
    path = os.path.join(root, "cam0", "data.csv")
    out = []
    for n, parts in _read_csv(path, 2):
        try:
            t = int(parts[0])
        except ValueError:
            raise DatasetError(f"{path}:{n}: timestamp not an integer") from None
        out.append((t, parts[1].strip()))
    return out


def start_copy(src, dst):
    """A working copy of the dataset (without its frames) in dst + '.partial', for frames
    to be written into; finish_copy renames it into place, so a failed run leaves no half
    dataset under dst."""
    if os.path.exists(dst):
        raise DatasetError(f"{dst}: exists (remove it or name another output)")
    tmp = dst + ".partial"
    if os.path.exists(tmp):
        shutil.rmtree(tmp)
    shutil.copytree(src, tmp, ignore=lambda d, names: names if os.path.basename(d) == "data"
                    and os.path.basename(os.path.dirname(d)) == "cam0" else [])
    return tmp


def finish_copy(tmp, dst):
    os.replace(tmp, dst)
