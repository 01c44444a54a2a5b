#!/usr/bin/env python3
"""Calibrate a scenario's filter.consider pose bias on an ensemble of another seed.

Runs prenav_sim on a copy of SCENARIO whose pose_bias_sigma_m/_deg are zero (the copy sits
beside it, so its relative paths hold, and is removed afterwards), with --seed SEED (not the
scenario's own: the figures you report must come from runs the calibration did not see), then
scripts/measurement_errors.py --pose-bias on its output. Prints the two lines to put in the
scenario's filter.consider.

Usage: calibrate_pose_bias.py SCENARIO [--seed 1001] [--runs 30] [--sim build/apps/prenav_sim]
"""
import argparse
import os
import re
import subprocess
import sys
import tempfile


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("scenario")
    ap.add_argument("--seed", type=int, default=1001)
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--sim", default="build/apps/prenav_sim")
    ap.add_argument("--out", default=None, help="output folder (default: a temporary one)")
    a = ap.parse_args()
    text = open(a.scenario).read()
    for key in ("pose_bias_sigma_m", "pose_bias_sigma_deg"):
        text, n = re.subn(r"(\n\s*" + key + r":\s*)\[[^\]]*\]", r"\g<1>[0, 0, 0]", text)
        if n != 1:
            sys.exit(f"{a.scenario}: expected one filter.consider {key}")
    here = os.path.dirname(os.path.abspath(a.scenario))
    fd, copy = tempfile.mkstemp(prefix=".calibrate_", suffix=".yaml", dir=here)
    out = a.out or tempfile.mkdtemp(prefix="prenav_calibrate_")
    try:
        with os.fdopen(fd, "w") as f:
            f.write(text)
        subprocess.run([a.sim, copy, "--runs", str(a.runs), "--seed", str(a.seed), "--out", out,
                        "--no-plots"], check=True, stdout=subprocess.DEVNULL)
    finally:
        os.remove(copy)
    script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "measurement_errors.py")
    subprocess.run([sys.executable, script, out, "--pose-bias"], check=True)


if __name__ == "__main__":
    main()
