"""The gallery script runs and makes every image (short logs, no browser), under ./out/."""

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_gallery_makes_the_docs_images(tmp_path, capsys, monkeypatch):
    from PIL import Image

    images = {p.name: p.read_bytes() for p in (ROOT / "docs" / "img").iterdir()}
    monkeypatch.chdir(tmp_path)  # the default output directory is out/visualisation_gallery

    sys.path.insert(0, str(ROOT / "examples"))
    try:
        import visualisation_gallery
    finally:
        sys.path.remove(str(ROOT / "examples"))
    assert visualisation_gallery.main(["--duration", "3"]) == 0
    out = tmp_path / "out" / "visualisation_gallery"
    names = {"waveforms.png", "method_errors.png"}
    assert {p.name for p in out.iterdir()} == names  # the demo log was removed
    assert {p.name: p.read_bytes() for p in (ROOT / "docs" / "img").iterdir()} == images
    for name in names:
        with Image.open(out / name) as img:
            assert np.asarray(img.convert("L"), dtype=float).std() > 10
    assert "dynid plot: wrote" in capsys.readouterr().out
