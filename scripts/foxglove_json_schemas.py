"""JSON Schemas of the Foxglove message types scripts/write_mcap.py writes, for MCAP's
"jsonschema" schema encoding (messages "json"-encoded). Foxglove picks its panels by the
schema name (foxglove.CompressedImage, ...) and reads the fields named here; written from
Foxglove's published message definitions (field names, types, units), the fields prenav fills.

The prenav.* types are this project's own (per-frame status, covariance, summary).
"""


def _num():
    return {"type": "number"}


def _int():
    return {"type": "integer"}


def _str():
    return {"type": "string"}


def _obj(title, props, description=""):
    o = {"title": title, "type": "object", "properties": props}
    if description:
        o["description"] = description
    return o


def _array(items):
    return {"type": "array", "items": items}


def _time():
    return _obj("time", {"sec": {"type": "integer", "minimum": 0},
                         "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}})


def _duration():
    return _obj("duration", {"sec": _int(),
                             "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}})


def _vector3():
    return _obj("foxglove.Vector3", {"x": _num(), "y": _num(), "z": _num()})


def _point3():
    return _obj("foxglove.Point3", {"x": _num(), "y": _num(), "z": _num()})


def _quaternion():
    return _obj("foxglove.Quaternion", {"x": _num(), "y": _num(), "z": _num(), "w": _num()})


def _pose():
    return _obj("foxglove.Pose", {"position": _vector3(), "orientation": _quaternion()})


def _color():
    return _obj("foxglove.Color", {"r": _num(), "g": _num(), "b": _num(), "a": _num()})


def _frame_transform():
    return _obj("foxglove.FrameTransform", {
        "timestamp": _time(), "parent_frame_id": _str(), "child_frame_id": _str(),
        "translation": _vector3(), "rotation": _quaternion()},
        "A transform between two reference frames in 3D space")


def _scene_entity():
    sphere = _obj("foxglove.SpherePrimitive",
                  {"pose": _pose(), "size": _vector3(), "color": _color()})
    triangles = _obj("foxglove.TriangleListPrimitive", {
        "pose": _pose(), "points": _array(_point3()), "color": _color(),
        "colors": _array(_color()), "indices": _array({"type": "integer", "minimum": 0})})
    kv = _obj("foxglove.KeyValuePair", {"key": _str(), "value": _str()})
    return _obj("foxglove.SceneEntity", {
        "timestamp": _time(), "frame_id": _str(), "id": _str(), "lifetime": _duration(),
        "frame_locked": {"type": "boolean"}, "metadata": _array(kv),
        "arrows": _array({"type": "object"}), "cubes": _array({"type": "object"}),
        "spheres": _array(sphere), "cylinders": _array({"type": "object"}),
        "lines": _array({"type": "object"}), "triangles": _array(triangles),
        "texts": _array({"type": "object"}), "models": _array({"type": "object"})},
        "A visual element in a 3D scene")


def schemas():
    """name -> JSON Schema (a dict)."""
    s = {}
    s["foxglove.CompressedImage"] = _obj("foxglove.CompressedImage", {
        "timestamp": _time(), "frame_id": _str(),
        "data": {"type": "string", "contentEncoding": "base64"},
        "format": _str()}, "A compressed image")
    s["foxglove.CameraCalibration"] = _obj("foxglove.CameraCalibration", {
        "timestamp": _time(), "frame_id": _str(), "width": _int(), "height": _int(),
        "distortion_model": _str(), "D": _array(_num()),
        "K": {"type": "array", "items": _num(), "minItems": 9, "maxItems": 9},
        "R": {"type": "array", "items": _num(), "minItems": 9, "maxItems": 9},
        "P": {"type": "array", "items": _num(), "minItems": 12, "maxItems": 12}},
        "Camera calibration parameters")
    s["foxglove.PoseInFrame"] = _obj("foxglove.PoseInFrame", {
        "timestamp": _time(), "frame_id": _str(), "pose": _pose()},
        "A timestamped pose for an object or reference frame in 3D space")
    s["foxglove.FrameTransforms"] = _obj("foxglove.FrameTransforms", {
        "transforms": _array(_frame_transform())}, "An array of FrameTransform messages")
    s["foxglove.SceneUpdate"] = _obj("foxglove.SceneUpdate", {
        "deletions": _array(_obj("foxglove.SceneEntityDeletion", {
            "timestamp": _time(), "type": _int(), "id": _str()})),
        "entities": _array(_scene_entity())}, "An update to the entities displayed in a 3D scene")
    s["foxglove.Log"] = _obj("foxglove.Log", {
        "timestamp": _time(), "level": {"type": "integer", "enum": [0, 1, 2, 3, 4, 5]},
        "message": _str(), "name": _str(), "file": _str(), "line": _int()},
        "A log message")
    nullable = {"type": ["number", "null"]}
    xyz = _obj("prenav.Xyz", {"x": nullable, "y": nullable, "z": nullable})
    s["prenav.FrameStatus"] = _obj("prenav.FrameStatus", {
        "timestamp": _time(), "t_s": _num(), "has_frame": {"type": "boolean"},
        "outcome": _str(), "accepted": {"type": "boolean"}, "reason": _str(),
        "nis": nullable, "pl_radial_m": nullable, "alert_limit_m": nullable,
        "alert": {"type": "boolean"}, "err_m": nullable, "three_sigma_m": nullable,
        "err_W_m": xyz, "sigma_W_m": xyz, "pl_W_m": xyz, "err_att_W_deg": xyz,
        "sigma_att_W_deg": xyz},
        "One logged row of a prenav run: the frame's outcome and the estimate's figures")
    s["prenav.PoseCovariance"] = _obj("prenav.PoseCovariance", {
        "timestamp": _time(), "frame_id": _str(),
        "covariance": {"type": "array", "items": _num(), "minItems": 36, "maxItems": 36},
        "sigma_position_m": xyz, "sigma_attitude_deg": xyz},
        "Covariance (row-major 6x6) of [dp (m); dphi (rad)] of the tanker pose, frame_id axes")
    s["prenav.Summary"] = _obj("prenav.Summary", {
        "timestamp": _time(), "summary": {"type": "object"}},
        "The run's summary.json (README, Outputs of prenav_sim)")
    return s
