"""The examples run and show what they say (STYLE 13: examples cannot rot)."""

import runpy
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_identify_arm4_example_beats_finite_differences():
    module = runpy.run_path(str(ROOT / "examples" / "identify_arm4.py"))
    errors = module["main"](duration=20.0)
    assert errors["regressive (auto)"] < 0.02
    assert errors["finite differences"] > 10 * errors["regressive (auto)"]
    assert "identify_arm4" not in sys.modules
