#!/usr/bin/env python3
"""Turn the folder prenav_replay / prenav_sim --mcap leaves (include/prenav/viz/mcap_bundle.hpp)
into an MCAP file that Foxglove opens: every channel in a Foxglove schema (JSON encoding,
scripts/foxglove_json_schemas.py) or a prenav one, written with the Python `mcap` library.

    VENV/bin/python scripts/write_mcap.py BUNDLE --out FILE.mcap [--summary summary.json]

(VENV from scripts/make-viz-venv.sh.) The file is written to FILE.mcap.tmp and renamed.

Channels (topic: schema, messages):
  /camera/image          foxglove.CompressedImage     one per frame, PNG, as delivered
  /camera/overlay        foxglove.CompressedImage     one per frame, the overlay (JPEG)
  /camera/calibration    foxglove.CameraCalibration   one per frame: the lens of /camera/image
  /tf                    foxglove.FrameTransforms     one per row: receiver -> tanker (estimate),
                                                      receiver -> tanker_truth, receiver -> camera,
                                                      ned -> receiver (where known)
  /tanker/pose/estimate  foxglove.PoseInFrame         one per row, in the receiver body frame W
  /tanker/pose/truth     foxglove.PoseInFrame         one per row with truth
  /tanker/pose/covariance prenav.PoseCovariance       one per row: the 6x6 of [dp; dphi] in W
  /tanker/uncertainty    foxglove.SceneUpdate         one per row: the 3 sigma position ellipsoid
  /receiver/pose         foxglove.PoseInFrame         one per row with a receiver pose, local NED
  /tanker/model          foxglove.SceneUpdate         one: the prediction model on "tanker" (grey)
                                                      and on "tanker_truth" (green, translucent)
  /status                prenav.FrameStatus           one per row
  /log                   foxglove.Log                 one per frame: outcome and reason
  /summary               prenav.Summary               one, at the end (with --summary)
Frames: receiver (W: x forward, y right, z down), tanker / tanker_truth (L), camera (x right,
y down, z along the optical axis), ned (north-east-down at the receiver's first position).
"""
import argparse
import base64
import json
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from foxglove_json_schemas import schemas  # noqa: E402

try:
    from mcap.writer import Writer
except ImportError:  # pragma: no cover - said to the user
    sys.stderr.write("write_mcap.py: the Python package mcap is missing "
                     "(scripts/make-viz-venv.sh makes a venv with it)\n")
    sys.exit(2)


def stamp(t_ns):
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def vec3(v):
    return {"x": v[0], "y": v[1], "z": v[2]}


def xyz(v):
    return {"x": None, "y": None, "z": None} if v is None else vec3(v)


def quat(q):
    return {"x": q[0], "y": q[1], "z": q[2], "w": q[3]}


def pose(p, q):
    return {"position": vec3(p), "orientation": quat(q)}


def transform(t_ns, parent, child, p, q):
    return {"timestamp": stamp(t_ns), "parent_frame_id": parent, "child_frame_id": child,
            "translation": vec3(p), "rotation": quat(q)}


def symmetric_eigen3(a):
    """Eigenvalues and eigenvectors (columns) of a symmetric 3x3, by Jacobi rotations."""
    a = [row[:] for row in a]
    v = [[1.0 if i == j else 0.0 for j in range(3)] for i in range(3)]
    for _ in range(50):
        off = max(abs(a[0][1]), abs(a[0][2]), abs(a[1][2]))
        if off < 1e-15 * max(1e-300, abs(a[0][0]) + abs(a[1][1]) + abs(a[2][2])):
            break
        for p, q in ((0, 1), (0, 2), (1, 2)):
            if a[p][q] == 0.0:
                continue
            theta = 0.5 * math.atan2(2 * a[p][q], a[q][q] - a[p][p])
            c, s = math.cos(theta), math.sin(theta)
            for k in range(3):
                akp, akq = a[k][p], a[k][q]
                a[k][p], a[k][q] = c * akp - s * akq, s * akp + c * akq
            for k in range(3):
                apk, aqk = a[p][k], a[q][k]
                a[p][k], a[q][k] = c * apk - s * aqk, s * apk + c * aqk
            for k in range(3):
                vkp, vkq = v[k][p], v[k][q]
                v[k][p], v[k][q] = c * vkp - s * vkq, s * vkp + c * vkq
    return [a[i][i] for i in range(3)], v


def quat_of_matrix(m):
    """x y z w of a rotation matrix (columns: the rotated axes)."""
    det = (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
           - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
           + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))
    if det < 0:  # eigenvectors may come as a reflection: flip one axis
        for r in range(3):
            m[r][2] = -m[r][2]
    tr = m[0][0] + m[1][1] + m[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        w, x = 0.25 * s, (m[2][1] - m[1][2]) / s
        y, z = (m[0][2] - m[2][0]) / s, (m[1][0] - m[0][1]) / s
    elif m[0][0] > m[1][1] and m[0][0] > m[2][2]:
        s = math.sqrt(1.0 + m[0][0] - m[1][1] - m[2][2]) * 2
        w, x = (m[2][1] - m[1][2]) / s, 0.25 * s
        y, z = (m[0][1] + m[1][0]) / s, (m[0][2] + m[2][0]) / s
    elif m[1][1] > m[2][2]:
        s = math.sqrt(1.0 + m[1][1] - m[0][0] - m[2][2]) * 2
        w, x = (m[0][2] - m[2][0]) / s, (m[0][1] + m[1][0]) / s
        y, z = 0.25 * s, (m[1][2] + m[2][1]) / s
    else:
        s = math.sqrt(1.0 + m[2][2] - m[0][0] - m[1][1]) * 2
        w, x = (m[1][0] - m[0][1]) / s, (m[0][2] + m[2][0]) / s
        y, z = (m[1][2] + m[2][1]) / s, 0.25 * s
    return [x, y, z, w]


def ellipsoid(t_ns, p, cov36):
    """The 3 sigma position ellipsoid of a 6x6 covariance, as a SpherePrimitive in W."""
    c = [[cov36[6 * r + k] for k in range(3)] for r in range(3)]
    if any(x is None for row in c for x in row):
        return None
    values, vectors = symmetric_eigen3(c)
    size = {"x": 6 * math.sqrt(max(values[0], 0.0)), "y": 6 * math.sqrt(max(values[1], 0.0)),
            "z": 6 * math.sqrt(max(values[2], 0.0))}  # diameters: 2 x 3 sigma
    return {"timestamp": stamp(t_ns), "frame_id": "receiver", "id": "tanker_3sigma",
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": False, "metadata": [],
            "arrows": [], "cubes": [], "cylinders": [], "lines": [], "triangles": [],
            "texts": [], "models": [],
            "spheres": [{"pose": pose(p, quat_of_matrix(vectors)), "size": size,
                         "color": {"r": 1.0, "g": 0.3, "b": 0.3, "a": 0.35}}]}


def mesh_entity(t_ns, mesh, frame, entity_id, color):
    pts = mesh["positions_L_m"]
    points = [{"x": pts[i], "y": pts[i + 1], "z": pts[i + 2]} for i in range(0, len(pts), 3)]
    return {"timestamp": stamp(t_ns), "frame_id": frame, "id": entity_id,
            "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": True, "metadata": [],
            "arrows": [], "cubes": [], "spheres": [], "cylinders": [], "lines": [],
            "texts": [], "models": [],
            "triangles": [{"pose": pose([0, 0, 0], [0, 0, 0, 1]), "points": points,
                           "color": color, "colors": [], "indices": mesh["indices"]}]}


class Out:
    def __init__(self, writer):
        self.writer = writer
        self.schemas = schemas()
        self.schema_ids = {}
        self.channels = {}

    def channel(self, topic, schema):
        if topic not in self.channels:
            if schema not in self.schema_ids:
                self.schema_ids[schema] = self.writer.register_schema(
                    name=schema, encoding="jsonschema",
                    data=json.dumps(self.schemas[schema]).encode())
            self.channels[topic] = self.writer.register_channel(
                topic=topic, message_encoding="json", schema_id=self.schema_ids[schema])
        return self.channels[topic]

    def put(self, topic, schema, t_ns, message):
        self.writer.add_message(self.channel(topic, schema), log_time=t_ns,
                                data=json.dumps(message, allow_nan=False).encode(),
                                publish_time=t_ns)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("bundle")
    ap.add_argument("--out", required=True)
    ap.add_argument("--summary")
    a = ap.parse_args()
    try:
        with open(os.path.join(a.bundle, "meta.json")) as f:
            meta = json.load(f)
        with open(os.path.join(a.bundle, "mesh.json")) as f:
            mesh = json.load(f)
        with open(os.path.join(a.bundle, "rows.jsonl")) as f:
            rows = [json.loads(line) for line in f if line.strip()]
    except (OSError, ValueError) as e:
        sys.stderr.write("write_mcap.py: %s: %s\n" % (a.bundle, e))
        return 2
    summary = None
    if a.summary:
        with open(a.summary) as f:
            summary = json.load(f)
    tmp = a.out + ".tmp"
    with open(tmp, "wb") as stream:
        writer = Writer(stream)
        writer.start(profile="", library="prenav write_mcap.py")
        out = Out(writer)
        cam = meta["camera"]
        mount = meta["camera_mount"]
        # The lens of the frames as delivered (/camera/image): ROS's names for Kalibr's models.
        k = cam.get("distortion_coefficients", [0, 0, 0, 0])
        if cam.get("distortion_model") == "equidistant":
            model, d = "kannala_brandt", list(k)
        else:
            model, d = "plumb_bob", [k[0], k[1], k[2], k[3], 0.0]
        t_first = rows[0]["t_ns"] if rows else 0
        out.put("/tanker/model", "foxglove.SceneUpdate", t_first, {"deletions": [], "entities": [
            mesh_entity(t_first, mesh, "tanker", "tanker_model",
                        {"r": 0.75, "g": 0.75, "b": 0.78, "a": 1.0}),
            mesh_entity(t_first, mesh, "tanker_truth", "tanker_truth_model",
                        {"r": 0.2, "g": 0.9, "b": 0.3, "a": 0.3})]})
        for r in rows:
            t = r["t_ns"]
            est = r["estimate"]
            tf = [transform(t, "receiver", "tanker", est["p_LW_W_m"], est["q_L_W"]),
                  transform(t, "receiver", "camera", mount["p_c_W_m"], mount["q_c_W"])]
            if r["truth"]:
                tf.append(transform(t, "receiver", "tanker_truth", r["truth"]["p_LW_W_m"],
                                    r["truth"]["q_L_W"]))
            if r["receiver"]:
                tf.append(transform(t, "ned", "receiver", r["receiver"]["p_n_m"],
                                    r["receiver"]["q_W_n"]))
            out.put("/tf", "foxglove.FrameTransforms", t, {"transforms": tf})
            out.put("/tanker/pose/estimate", "foxglove.PoseInFrame", t, {
                "timestamp": stamp(t), "frame_id": "receiver",
                "pose": pose(est["p_LW_W_m"], est["q_L_W"])})
            cov = est["cov_W"]
            sig = [math.sqrt(cov[7 * i]) if cov[7 * i] is not None and cov[7 * i] >= 0 else None
                   for i in range(6)]
            out.put("/tanker/pose/covariance", "prenav.PoseCovariance", t, {
                "timestamp": stamp(t), "frame_id": "receiver",
                "covariance": [x if x is not None else 0.0 for x in cov],
                "sigma_position_m": xyz(sig[:3]),
                "sigma_attitude_deg": xyz([None if s is None else math.degrees(s)
                                           for s in sig[3:]])})
            e = ellipsoid(t, est["p_LW_W_m"], cov)
            out.put("/tanker/uncertainty", "foxglove.SceneUpdate", t,
                    {"deletions": [], "entities": [e] if e else []})
            if r["truth"]:
                out.put("/tanker/pose/truth", "foxglove.PoseInFrame", t, {
                    "timestamp": stamp(t), "frame_id": "receiver",
                    "pose": pose(r["truth"]["p_LW_W_m"], r["truth"]["q_L_W"])})
            if r["receiver"]:
                out.put("/receiver/pose", "foxglove.PoseInFrame", t, {
                    "timestamp": stamp(t), "frame_id": "ned",
                    "pose": pose(r["receiver"]["p_n_m"], r["receiver"]["q_W_n"])})
            has_frame = r["frame"] is not None
            s3 = r.get("sigma_m")
            out.put("/status", "prenav.FrameStatus", t, {
                "timestamp": stamp(t), "t_s": r["t_s"], "has_frame": has_frame,
                "outcome": r["outcome"], "accepted": r["outcome"] == "ok",
                "reason": r["reason"], "nis": r["nis"], "pl_radial_m": r["pl_radial_m"],
                "alert_limit_m": r["alert_limit_m"], "alert": r["alert"], "err_m": r["err_m"],
                "three_sigma_m": None if s3 is None else 3 * s3,
                "err_W_m": xyz(r.get("err_W_m")), "sigma_W_m": xyz(r.get("sigma_W_m")),
                "pl_W_m": xyz(r.get("pl_W_m")), "err_att_W_deg": xyz(r.get("err_att_W_deg")),
                "sigma_att_W_deg": xyz(r.get("sigma_att_W_deg"))})
            if not has_frame:
                continue
            k = r["frame"]
            for topic, name, fmt in (("/camera/image", "cam_%06d.png", "png"),
                                     ("/camera/overlay", "overlay_%06d.jpg", "jpeg")):
                with open(os.path.join(a.bundle, "images", name % k), "rb") as f:
                    data = base64.b64encode(f.read()).decode()
                out.put(topic, "foxglove.CompressedImage", t, {
                    "timestamp": stamp(t), "frame_id": "camera", "data": data, "format": fmt})
            fx, fy, cx, cy = cam["fx_px"], cam["fy_px"], cam["cx_px"], cam["cy_px"]
            out.put("/camera/calibration", "foxglove.CameraCalibration", t, {
                "timestamp": stamp(t), "frame_id": "camera", "width": cam["width_px"],
                "height": cam["height_px"], "distortion_model": model, "D": d,
                "K": [fx, 0, cx, 0, fy, cy, 0, 0, 1],
                "R": [1, 0, 0, 0, 1, 0, 0, 0, 1], "P": [fx, 0, cx, 0, 0, fy, cy, 0, 0, 0, 1, 0]})
            accepted = r["outcome"] == "ok"
            message = "t %.1f s: %s%s" % (r["t_s"], r["outcome"],
                                          (": " + r["reason"]) if r["reason"] else "")
            out.put("/log", "foxglove.Log", t, {
                "timestamp": stamp(t), "level": 2 if accepted else 3, "message": message,
                "name": "prenav", "file": "", "line": 0})
        if summary is not None:
            t_last = rows[-1]["t_ns"] if rows else 0
            clean = json.loads(json.dumps(summary), parse_constant=lambda c: None)
            out.put("/summary", "prenav.Summary", t_last, {"timestamp": stamp(t_last),
                                                           "summary": clean})
            writer.add_metadata("prenav_summary", {"summary.json": json.dumps(clean)})
        writer.add_metadata("prenav", {"name": str(meta.get("name", "")),
                                       "receiver_pose_source": str(meta.get("receiver_source"))})
        writer.finish()
    os.replace(tmp, a.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
