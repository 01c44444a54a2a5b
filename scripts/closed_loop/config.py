"""The closed-loop scenario files (config/scenarios/closed_loop_*.yaml), validated key by key:
every error is one ConfigError "file:line: key: what", and the driver exits with status 2.
"""
import math
import os

import yaml


class ConfigError(Exception):
    pass


def _num(lo=-math.inf, hi=math.inf, integer=False, lo_open=False):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or (integer and not isinstance(v, int)):
            return "must be " + ("an integer" if integer else "a number")
        if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
            return f"must be in {'(' if lo_open else '['}{lo}, {hi}], got {v}"
        return None
    return check


def _vec3(v):
    if not isinstance(v, list) or len(v) != 3 or any(_num()(x) for x in v):
        return "must be a list of 3 numbers"
    return None


def _choice(*names):
    return lambda v: None if v in names else f"must be one of {', '.join(names)}, got {v!r}"


def _text(v):
    return None if isinstance(v, str) and v else "must be a non-empty string"


POS = _num(0.0, lo_open=True)
NONNEG = _num(0.0)
SCHEMA = {
    "closed_loop": {
        "name": _text, "description": _text, "approaches": _num(1, 100000, integer=True),
        "seed": _num(0, 2**63, integer=True), "duration_s": POS,
        "base_scenario": _text,  # camera, filter, IMU, image update, truth frames
    },
    "tanker": {
        "aircraft": _text, "lat_deg": _num(-89, 89), "lon_deg": _num(-180, 180),
        "alt_m": _num(300, 15000), "speed_m_per_s": _num(80, 300), "heading_deg": _num(-360, 360),
        "turn_rate_deg_per_s": _num(-3.0, 3.0), "turn_start_s": NONNEG,
        "turbulence": _choice("none", "light", "moderate"), "cg_L_m": _vec3,
    },
    "receiver": {
        "aircraft": _text, "box_min_W_m": _vec3, "box_max_W_m": _vec3,
    },
    "camera": {
        "rate_hz": _num(0.1, 30), "transport_delay_s": _num(0.0, 0.5),
        "processing_s": _num(0.0, 2.0),
    },
    "approach": {
        "observation_from_nozzle_L_m": _vec3, "observation_dwell_s": NONNEG,
        "join_speed_m_per_s": POS, "precontact_tolerance_m": POS, "precontact_dwell_s": NONNEG,
        "closure_m_per_s": POS, "hold_s": POS, "disconnect_m_per_s": POS,
        "controller_rate_hz": _num(50, 1000), "initial_error_sigma_m": NONNEG,
        "initial_error_sigma_deg": NONNEG, "join_alert_limit_m": POS,
        "frames_from": _choice("observation", "precontact"),
        "gate": _choice("protection_level", "fault_free"), "abort_after_s": NONNEG,
    },
    "metrics": {
        "envelope_radius_m": POS, "contact_min_s": POS, "safety_margin_m": NONNEG,
        "separation_spacing_m": POS, "separation_exclude": lambda v: (
            None if isinstance(v, list) and all(isinstance(x, str) for x in v)
            else "must be a list of part names"),
    },
}


def _compose(path):
    try:
        with open(path, encoding="utf-8") as f:
            return yaml.compose(f)
    except OSError as e:
        raise ConfigError(f"{path}: cannot read: {e.strerror}") from None
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        line = mark.line + 1 if mark else 0
        raise ConfigError(f"{path}:{line}: not YAML: {getattr(e, 'problem', e)}") from None


def read(path):
    """The file as a dict of sections (every key required, nothing unknown)."""
    root = _compose(path)
    if not isinstance(root, yaml.MappingNode):
        raise ConfigError(f"{path}:1: the file must be a mapping of sections")
    out, seen = {}, set()
    for knode, vnode in root.value:
        sec = knode.value
        line = knode.start_mark.line + 1
        if sec not in SCHEMA:
            raise ConfigError(f"{path}:{line}: {sec}: unknown section ({', '.join(SCHEMA)})")
        if not isinstance(vnode, yaml.MappingNode):
            raise ConfigError(f"{path}:{line}: {sec}: must be a mapping")
        seen.add(sec)
        got = {}
        for k2, v2 in vnode.value:
            key, kline = k2.value, k2.start_mark.line + 1
            if key not in SCHEMA[sec]:
                raise ConfigError(f"{path}:{kline}: {sec}.{key}: unknown key "
                                  f"({', '.join(SCHEMA[sec])})")
            value = yaml.safe_load(yaml.serialize(v2))
            why = SCHEMA[sec][key](value)
            if why:
                raise ConfigError(f"{path}:{kline}: {sec}.{key}: {why}")
            got[key] = value
        for key in SCHEMA[sec]:
            if key not in got:
                raise ConfigError(f"{path}:{line}: {sec}.{key}: missing")
        out[sec] = got
    for sec in SCHEMA:
        if sec not in seen:
            raise ConfigError(f"{path}:1: {sec}: missing section")
    base = os.path.join(os.path.dirname(os.path.abspath(path)), out["closed_loop"]["base_scenario"])
    if not os.path.exists(base):
        line = _line_of(root, "closed_loop", "base_scenario")
        raise ConfigError(f"{path}:{line}: closed_loop.base_scenario: no such file: {base}")
    out["closed_loop"]["base_scenario"] = base
    lo, hi = out["receiver"]["box_min_W_m"], out["receiver"]["box_max_W_m"]
    if any(a >= b for a, b in zip(lo, hi)):
        line = _line_of(root, "receiver", "box_max_W_m")
        raise ConfigError(f"{path}:{line}: receiver.box_max_W_m: must exceed box_min_W_m per axis")
    return out


def _line_of(root, sec, key):
    for knode, vnode in root.value:
        if knode.value == sec:
            for k2, _ in vnode.value:
                if k2.value == key:
                    return k2.start_mark.line + 1
    return 1
