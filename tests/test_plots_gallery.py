"""The README's gallery script runs and makes every image (short logs, no browser)."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_gallery_makes_the_readme_images(tmp_path, capsys):
    from PIL import Image

    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import visualisation_gallery
    finally:
        sys.path.remove(str(ROOT / "examples"))
    assert visualisation_gallery.main([str(tmp_path), "--duration", "3"]) == 0
    names = {"waveforms.png", "method_errors.png"}
    assert {p.name for p in tmp_path.iterdir()} == names  # the demo log was removed
    for name in names:
        with Image.open(tmp_path / name) as img:
            assert np.asarray(img.convert("L"), dtype=float).std() > 10
    assert "dynid plot: wrote" in capsys.readouterr().out
