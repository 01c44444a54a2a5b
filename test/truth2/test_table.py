"""scripts/truth2_table.py: its chi-square bounds and its pooling, on replay folders made here."""
import json
import os
import subprocess
import sys

import pytest

from conftest import ROOT

sys.path.insert(0, os.path.join(ROOT, "scripts"))
import truth2_table  # noqa: E402

TABLE = os.path.join(ROOT, "scripts", "truth2_table.py")


@pytest.mark.parametrize("k,lower,upper", [
    # chi-square quantiles at 0.025 and 0.975 from the printed tables (to 5 figures):
    # Wilson-Hilferty is within 2e-3 relative from k = 30
    (30, 16.791, 46.979), (60, 40.482, 83.298), (100, 74.222, 129.561)])
def test_wilson_hilferty_quantiles(k, lower, upper):
    z = truth2_table.Z975
    assert abs(truth2_table.chi2_quantile(-z, k) / lower - 1) < 2e-3
    assert abs(truth2_table.chi2_quantile(z, k) / upper - 1) < 2e-3


def _replay(path, rows, nees_mean, nis_mean):
    """A replay folder as prenav_replay writes it: runs/run_0000.csv and summary.json."""
    os.makedirs(os.path.join(path, "runs"))
    with open(os.path.join(path, "runs", "run_0000.csv"), "w") as f:
        f.write("# prenav_sim scenario=x run=0\n")
        f.write("t_s,err_x_m,err_y_m,err_z_m,sigma_x_m,sigma_y_m,sigma_z_m,nees,nis,status\n")
        for r in rows:
            f.write(",".join(str(x) for x in r) + "\n")
    with open(os.path.join(path, "summary.json"), "w") as f:
        json.dump({"nees": {"mean": nees_mean}, "nis": {"mean": nis_mean},
                   "integrity": {"divergent_runs": 0}}, f)


def test_pooling_of_two_runs_and_the_summary_check(tmp_path):
    # run A: NEES 4 and 8 after t = 0 (the t = 0 row, 100, is left out as the summary does),
    # one accepted update with NIS 6; run B: NEES 6, 6 and NIS 5, 7
    a = [(0, 9, 9, 9, 1, 1, 1, 100, "nan", "none"), (10, 0.1, 0.2, -0.2, 0.1, 0.1, 0.1, 4, 6, "ok"),
         (11, 0.1, 0.0, 0.0, 0.1, 0.1, 0.1, 8, "nan", "gated")]
    b = [(0, 9, 9, 9, 1, 1, 1, 50, "nan", "none"), (10, 0.3, 0.0, 0.0, 0.1, 0.1, 0.1, 6, 5, "ok"),
         (11, 0.1, 0.0, 0.0, 0.1, 0.1, 0.1, 6, 7, "ok")]
    for seed, rows, nees, nis in (("201", a, 6.0, 6.0), ("202", b, 6.0, 6.0)):
        for gen in ("own", "truth2"):
            _replay(tmp_path / "scen" / seed / gen, rows, nees, nis)
    runs = [truth2_table.read_run(str(tmp_path / "scen" / s / "own")) for s in ("201", "202")]
    p = truth2_table.pooled(runs)
    assert p["nees"] == pytest.approx(6.0) and p["nis"] == pytest.approx(6.0)
    assert (p["accepted"], p["frames"]) == (3, 4)
    # x from 10 s: 0.1, 0.1, 0.3, 0.1 -> sqrt(0.12 / 4)
    assert p["rms"][0] == pytest.approx((0.12 / 4) ** 0.5)
    assert p["error_over_sigma_rms"][1] == pytest.approx(1.0)  # 2, 0, 0, 0 sigma: sqrt(4/4)
    out = subprocess.run([sys.executable, TABLE, str(tmp_path)], capture_output=True, text=True,
                         check=True).stdout
    assert "| scen | truth2 (Embree) | 2 | 3/4 (75%) | 0 |" in out
    # a summary that disagrees with its CSV is refused, naming the file
    _replay(tmp_path / "bad" / "201" / "own", a, 5.0, 6.0)
    _replay(tmp_path / "bad" / "201" / "truth2", a, 6.0, 6.0)
    r = subprocess.run([sys.executable, TABLE, str(tmp_path)], capture_output=True, text=True)
    assert r.returncode != 0 and "bad/201/own/runs/run_0000.csv: nees mean" in r.stderr
