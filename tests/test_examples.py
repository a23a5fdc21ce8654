"""The examples run and show what they say (STYLE 13: examples cannot rot).

They write only into the output directory they are given (by default under ``./out/``, which git
ignores), never into the checkout: the images the docs use stay as they are.
"""

import hashlib
import runpy
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def tracked_state() -> dict[str, str]:
    """Every file under docs/ and examples/ with the hash of its content."""
    return {
        str(p.relative_to(ROOT)): hashlib.sha256(p.read_bytes()).hexdigest()
        for folder in ("docs", "examples")
        for p in sorted((ROOT / folder).rglob("*"))
        if p.is_file() and "__pycache__" not in p.parts
    }


@pytest.mark.slow
def test_identify_arm4_example_beats_finite_differences():
    module = runpy.run_path(str(ROOT / "examples" / "identify_arm4.py"))
    errors = module["main"](duration=20.0)
    assert errors["regressive (auto)"] < 0.02
    assert errors["finite differences"] > 10 * errors["regressive (auto)"]
    assert "identify_arm4" not in sys.modules


@pytest.mark.slow
def test_identify_ur5_from_wrong_urdf_example_corrects_the_urdf(tmp_path):
    before = tracked_state()
    module = runpy.run_path(str(ROOT / "examples" / "identify_ur5_from_wrong_urdf.py"))
    report = module["main"](tmp_path)
    assert tracked_state() == before
    val = report["validation_total"]
    # The perturbed URDF predicts the held-out torques 13 % off; the identified one, within
    # the torque quantisation (issue 5's goal: overall <= 0.2 %, worst joint <= 5 %).
    assert val["prior_truth_relative_rms"] > 0.05
    assert val["truth_relative_rms"] < 0.002 and val["truth_worst_nrmse"] < 0.05
    assert (tmp_path / "ur5_identified.urdf").is_file()
    assert (tmp_path / "torque_fit.png").is_file() and (tmp_path / "parameters.png").is_file()


@pytest.mark.parametrize("script", ["identify_ur5_from_wrong_urdf.py", "visualisation_gallery.py"])
def test_examples_write_under_out_by_default(script):
    # The default output directory, as --help states it: under ./out/, which .gitignore lists.
    done = subprocess.run(
        [sys.executable, str(ROOT / "examples" / script), "--help"],
        capture_output=True, text=True, check=True,
    )  # fmt: skip
    assert f"out/{Path(script).stem}" in done.stdout
    assert "/out/" in (ROOT / ".gitignore").read_text().split()
