"""Closed-loop ensembles: python -m closed_loop.ensemble CONFIG [--approaches N] [--seed S]
[--shard I/N] [--feeds prenav,truth,ins] [--out DIR] | --merge DIR... --out DIR

Each approach's seed depends only on the scenario seed and its index (numpy SeedSequence), and
the three feeds fly the same seeds, so shards merged equal one unsharded run. Bad input: one
message naming file:line: key or the argument, exit status 2.
"""
import argparse
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

from . import config, metrics

FEEDS = ("prenav", "truth", "ins")


def _atomic_json(path, obj):
    d = os.path.dirname(os.path.abspath(path))
    os.makedirs(d, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=d, prefix=".tmp_")
    with os.fdopen(fd, "w") as f:
        json.dump(obj, f, indent=1)
    os.replace(tmp, path)


def score(log, cfg, contact_L):
    """The figures of one approach from its log (truth and estimate at 10 Hz)."""
    me = cfg["metrics"]
    dt = float(log["dt_log"])
    d = np.linalg.norm(log["r_true"] - contact_L, axis=1)
    inside = d <= me["envelope_radius_m"]
    hold = log["phase"] == "hold"
    est_inside = np.linalg.norm(log["r_est"] - contact_L, axis=1) <= me["envelope_radius_m"]
    err = np.linalg.norm(log["r_est"] - log["r_true"], axis=1)
    longest = metrics.longest_run_s(inside, dt)
    first = next((k for k in range(len(inside)) if metrics.longest_run_s(inside[: k + 1], dt)
                  >= me["contact_min_s"]), None)
    exits = [k for k in metrics.exits(inside) if hold[k]]
    nav_exits = [k for k in exits if est_inside[k]]  # the controller believed it was inside
    phases = sorted(set(log["phase"].tolist()))
    return {
        "contact": bool(longest >= me["contact_min_s"]),
        "time_to_contact_s": float(log["t"][first] - me["contact_min_s"]) if first is not None else None,
        "time_in_envelope_s": float(inside.sum() * dt),
        "hold_outside_s": float((hold & ~inside).sum() * dt),
        "exits_in_hold": len(exits), "exits_nav": len(nav_exits),
        "min_separation_m": float(log["sep"].min()),
        "aborts": int(log["aborts"]), "completed": bool(log["completed"]),
        # Controller activity: the RMS of each command about its mean (aileron, elevator,
        # rudder, throttle; normalised units).
        "cmd_rms": np.asarray(log["cmd"]).std(axis=0).tolist(),
        "nav_error_rms_by_phase_m": {p: float(np.sqrt((err[log["phase"] == p] ** 2).mean()))
                                     for p in phases},
        "nav_error_max_m": float(err.max()),
        "pl_radial_median_m": float(np.median(log["pl"])),
    }


def summarize(rows, cfg):
    out = {}
    for feed in FEEDS:
        r = [x for x in rows if x["feed"] == feed]
        if not r:
            continue
        ttc = [x["time_to_contact_s"] for x in r if x["time_to_contact_s"] is not None]
        out[feed] = {
            "approaches": len(r),
            "contact_fraction": sum(x["contact"] for x in r) / len(r),
            "time_to_contact_s_median": float(np.median(ttc)) if ttc else None,
            "time_in_envelope_s_mean": float(np.mean([x["time_in_envelope_s"] for x in r])),
            "hold_outside_s_mean": float(np.mean([x["hold_outside_s"] for x in r])),
            "exits_in_hold": int(sum(x["exits_in_hold"] for x in r)),
            "exits_nav": int(sum(x["exits_nav"] for x in r)),
            "min_separation_m": float(min(x["min_separation_m"] for x in r)),
            "below_margin": int(sum(x["min_separation_m"] < cfg["metrics"]["safety_margin_m"]
                                    for x in r)),
            "aborts": int(sum(x["aborts"] for x in r)),
            "cmd_rms_mean": np.mean([x["cmd_rms"] for x in r], axis=0).tolist(),
            "nav_error_max_m_median": float(np.median([x["nav_error_max_m"] for x in r])),
            "nav_error_rms_by_phase_m": {
                p: float(np.sqrt(np.mean([x["nav_error_rms_by_phase_m"][p] ** 2 for x in r
                                          if p in x["nav_error_rms_by_phase_m"]])))
                for p in sorted({q for x in r for q in x["nav_error_rms_by_phase_m"]})},
            "wall_s_mean": float(np.mean([x["wall_s"] for x in r])),
        }
    if "prenav" in out and "truth" in out and out["truth"]["time_in_envelope_s_mean"] > 0:
        out["prenav_over_truth_time_in_envelope"] = (
            out["prenav"]["time_in_envelope_s_mean"] / out["truth"]["time_in_envelope_s_mean"])
    return out


def approach_seed(seed, index):
    return int(np.random.SeedSequence([seed, index]).generate_state(1)[0])


def main(argv=None):
    ap = argparse.ArgumentParser(prog="closed-loop", description=__doc__.split("\n")[0])
    ap.add_argument("config", nargs="?")
    ap.add_argument("--approaches", type=int)
    ap.add_argument("--seed", type=int)
    ap.add_argument("--shard", default="0/1")
    ap.add_argument("--feeds", default=",".join(FEEDS))
    ap.add_argument("--out")
    ap.add_argument("--merge", nargs="+")
    ap.add_argument("--no-plots", action="store_true")
    a = ap.parse_args(argv)

    def bad(msg):
        print(f"closed-loop: {msg}", file=sys.stderr)
        return 2

    if a.merge:
        if not a.out:
            return bad("--merge needs --out")
        rows, cfg = [], None
        for d in a.merge:
            try:
                with open(os.path.join(d, "approaches.json"), encoding="utf-8") as f:
                    part = json.load(f)
            except (OSError, ValueError) as e:
                return bad(f"--merge: {d}/approaches.json: {e}")
            rows += part["rows"]
            cfg = part["config"]
        rows.sort(key=lambda x: (x["feed"], x["index"]))
        _atomic_json(os.path.join(a.out, "approaches.json"), {"config": cfg, "rows": rows})
        _atomic_json(os.path.join(a.out, "summary.json"), summarize(rows, cfg))
        print(json.dumps(summarize(rows, cfg), indent=1))
        return 0
    if not a.config:
        return bad("a closed_loop_*.yaml is needed (or --merge)")
    try:
        cfg = config.read(a.config)
    except config.ConfigError as e:
        return bad(str(e))
    try:
        i_shard, n_shard = (int(x) for x in a.shard.split("/"))
        if not 0 <= i_shard < n_shard:
            raise ValueError
    except ValueError:
        return bad(f"--shard: must be I/N with 0 <= I < N, got '{a.shard}'")
    feeds = a.feeds.split(",")
    if any(f not in FEEDS for f in feeds):
        return bad(f"--feeds: each of {', '.join(FEEDS)}, got '{a.feeds}'")
    if a.approaches is not None and a.approaches < 1:
        return bad(f"--approaches: must be a positive integer, got {a.approaches}")
    n = a.approaches or cfg["closed_loop"]["approaches"]
    seed = cfg["closed_loop"]["seed"] if a.seed is None else a.seed
    out = a.out or os.path.join("closed_loop_out", cfg["closed_loop"]["name"])
    import prenav  # noqa: PLC0415 - after the arguments are checked

    from . import approach, plots  # noqa: PLC0415 - jsbsim is imported here

    rig = prenav.TruthRig(cfg["closed_loop"]["base_scenario"])
    contact_L = np.asarray(rig.info["contact_receptacle_L_m"])
    rows, t0 = [], time.time()
    for index in range(i_shard, n, n_shard):
        s = approach_seed(seed, index)
        for feed in feeds:
            t1 = time.time()
            log = approach.run(cfg, rig, prenav, feed, s)
            row = {"feed": feed, "index": index, "seed": s, "wall_s": time.time() - t1}
            row.update(score(log, cfg, contact_L))
            rows.append(row)
            print(f"approach {index} {feed}: contact {row['contact']} "
                  f"in-envelope {row['time_in_envelope_s']:.1f} s min sep "
                  f"{row['min_separation_m']:.2f} m aborts {row['aborts']} "
                  f"({row['wall_s']:.0f} s)", flush=True)
            if not a.no_plots and index == i_shard:
                plots.approach(log, rig.info, cfg, os.path.join(out, "plots", f"{feed}_{index}.png"))
        _atomic_json(os.path.join(out, "approaches.json"), {"config": cfg, "rows": rows})
    summary = summarize(rows, cfg)
    summary["wall_s"] = time.time() - t0
    _atomic_json(os.path.join(out, "summary.json"), summary)
    print(json.dumps(summary, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
