"""The examples run and show what they say (STYLE 13: examples cannot rot)."""

import runpy
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_identify_arm4_example_beats_finite_differences():
    module = runpy.run_path(str(ROOT / "examples" / "identify_arm4.py"))
    errors = module["main"](duration=20.0)
    assert errors["regressive (auto)"] < 0.02
    assert errors["finite differences"] > 10 * errors["regressive (auto)"]
    assert "identify_arm4" not in sys.modules


@pytest.mark.slow
def test_identify_ur5_from_wrong_urdf_example_corrects_the_urdf(tmp_path):
    module = runpy.run_path(str(ROOT / "examples" / "identify_ur5_from_wrong_urdf.py"))
    report = module["main"](tmp_path)
    val = report["validation_total"]
    # The perturbed URDF predicts the held-out torques 13 % off; the identified one, within
    # the torque quantisation (issue 5's goal: overall <= 0.2 %, worst joint <= 5 %).
    assert val["prior_truth_relative_rms"] > 0.05
    assert val["truth_relative_rms"] < 0.002 and val["truth_worst_nrmse"] < 0.05
    assert (tmp_path / "ur5_identified.urdf").is_file()
    assert (tmp_path / "torque_fit.png").is_file() and (tmp_path / "parameters.png").is_file()
