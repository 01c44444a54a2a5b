"""pytest setup of the second truth generator's tests: scripts/ on the path (the package
truth2 lives there), and one short dataset recorded by prenav_sim for the tests that compare
with prenav (PRENAV_SIM names the binary; without it those tests skip and say why)."""
import os
import re
import subprocess
import sys

import pytest

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.join(ROOT, "scripts"))


@pytest.fixture(scope="session")
def recorded(tmp_path_factory):
    """(dataset dir, prenav_sim run CSV) of 3 s of the main job's scenario, seed 7."""
    sim = os.environ.get("PRENAV_SIM")
    if not sim or not os.access(sim, os.X_OK):
        pytest.skip("PRENAV_SIM is not set to a built prenav_sim: no recorded dataset")
    work = tmp_path_factory.mktemp("recorded")
    with open(os.path.join(ROOT, "config", "scenarios", "precontact_nav_realistic.yaml")) as f:
        text = f.read()
    # 3 s instead of 60 (3 frames at 1 Hz), the model by absolute path (the copy lives elsewhere)
    text = re.sub(r"(?m)^(  duration_s:) 60$", r"\1 3", text)
    text = re.sub(r"(?m)^(  duration_s:) 62$", r"\1 5", text)
    text = text.replace("../../assets/kc135r.yaml", os.path.join(ROOT, "assets", "kc135r.yaml"))
    scenario = work / "scenario.yaml"
    scenario.write_text(text)
    subprocess.run([sim, str(scenario), "--runs", "1", "--seed", "7", "--threads", "1",
                    "--no-plots", "--write-dataset", str(work / "ds"), "--out", str(work / "sim")],
                   check=True, capture_output=True)
    return str(work / "ds"), str(work / "sim" / "runs" / "run_0000.csv")
