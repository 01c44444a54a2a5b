#!/usr/bin/env python3
"""Re-render every cam0 frame of a recorded dataset with the second truth generator
(scripts/truth2/, README "A second truth generator"): the same IMU, truth, initial state and
camera calibration, new frames. Run it with the venv of scripts/truth2-venv.sh:

  .venv-truth2/bin/python scripts/truth2-render.py DATASET OUT [--seed S] [--supersample N]

Bad input: one message naming the file (line, key) or argument, exit status 2; OUT is
written as OUT.partial and renamed when complete."""
import argparse
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

import numpy as np  # noqa: E402
import yaml  # noqa: E402
from PIL import Image  # noqa: E402

from truth2 import airframe, dataset  # noqa: E402
from truth2.render import RunRenderer  # noqa: E402

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _plain(x):
    """NumPy scalars and arrays as plain Python for YAML."""
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [_plain(v) for v in x]
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.floating):
        return float(x)
    return x


class _Parser(argparse.ArgumentParser):
    def error(self, message):  # one line naming the argument, exit status 2
        print(f"truth2-render: {message}", file=sys.stderr)
        sys.exit(2)


def main(argv):
    ap = _Parser(description=__doc__.split("\n\n")[0])
    ap.add_argument("dataset", help="recorded dataset (prenav_sim --write-dataset)")
    ap.add_argument("out", help="new dataset folder (must not exist)")
    ap.add_argument("--seed", type=int, default=1, help="seed of this run's draws (default 1)")
    ap.add_argument("--supersample", type=int, default=2,
                    help="n x n rays per pixel (default 2)")
    ap.add_argument("--model", default=os.path.join(ROOT, "assets", "kc135r.yaml"),
                    help="the tanker's sidecar YAML (default assets/kc135r.yaml)")
    a = ap.parse_args(argv)
    if a.supersample < 1 or a.supersample > 8:
        ap.error(f"--supersample: must be 1..8, got {a.supersample}")
    if a.seed < 0:
        ap.error(f"--seed: must be >= 0, got {a.seed}")
    try:
        lens, C_c_W, p_c_W = dataset.read_camera(a.dataset)
        truth = dataset.Truth(a.dataset)
        stamps = dataset.read_frames(a.dataset)
        try:
            tanker = airframe.load_airframe(a.model)
        except (OSError, ValueError, KeyError) as e:
            raise dataset.DatasetError(f"{a.model}: {e}") from None
        tmp = dataset.start_copy(a.dataset, a.out)
    except dataset.DatasetError as e:
        print(f"truth2-render: {e}", file=sys.stderr)
        return 2
    start = time.monotonic()
    run = RunRenderer(tanker, lens, C_c_W, p_c_W, truth, a.seed, a.supersample)
    try:
        for t_ns, name in stamps:
            img = run.frame(t_ns * 1e-9)
            Image.fromarray(img).save(os.path.join(tmp, "cam0", "data", name))
    except dataset.DatasetError as e:
        print(f"truth2-render: {os.path.join(a.dataset, 'cam0', 'data.csv')}: {e}",
              file=sys.stderr)
        return 2
    draws = _plain(run.draws)
    with open(os.path.join(tmp, "truth2_draws.yaml"), "w") as f:
        f.write("# what the second truth generator drew for this run (scripts/truth2)\n")
        yaml.safe_dump(draws, f, sort_keys=False)
    dataset.finish_copy(tmp, a.out)
    print(f"truth2-render: {len(stamps)} frames in {time.monotonic() - start:.1f} s -> {a.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
