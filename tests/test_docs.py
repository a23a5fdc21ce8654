"""The README stays a front page and the docs site covers the public API and every command.

The docs' first identification (docs/getting-started.md) is run as written, block by block, in a
temporary directory: each step must work on the files the step before made.
"""

import json
import os
import re
import shlex
import subprocess
import sys
from pathlib import Path

import pytest

import dynid
from dynid.cli import COMMANDS

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"


def code_blocks(text: str) -> list[tuple[str, str]]:
    """The fenced code blocks of a Markdown text, as (language, code)."""
    return re.findall(r"^```(\w+)\n(.*?)^```", text, flags=re.S | re.M)


def test_readme_is_a_front_page_with_the_two_quick_start_commands():
    text = (ROOT / "README.md").read_text()
    assert len(text.splitlines()) <= 300
    # As .ci/run reads it: the first ```bash block after "## Quick start".
    quick = text.split("\n## Quick start", 1)[1]
    lang, code = code_blocks(quick)[0]
    assert lang == "bash"
    assert [line for line in code.splitlines() if line.strip()] == [
        "pip install . && dynid paper",
        'pip install ".[test]" && python -m pytest',
    ]


def test_api_reference_documents_every_public_name():
    text = (DOCS / "api" / "index.rst").read_text()
    documented = set(re.findall(r"^\.\. auto(?:class|function|data):: dynid\.(\w+)$", text, re.M))
    public = set(dynid.__all__) - {"__version__"}
    assert public - documented == set(), "add them to docs/api/index.rst"
    assert documented - public == set(), "not in dynid.__all__"


def test_every_command_has_a_guide_page_in_the_toctree():
    toctree = (DOCS / "guide" / "index.md").read_text()
    for name in COMMANDS:
        assert (DOCS / "guide" / f"{name}.md").is_file(), f"docs/guide/{name}.md missing"
        assert re.search(rf"^{name}$", toctree, re.M), f"{name} not in docs/guide/index.md"
        page = (DOCS / "guide" / f"{name}.md").read_text()
        assert f"{{dynid-help}} {name}" in page, f"docs/guide/{name}.md shows no --help"


def test_docs_images_exist():
    for page in [ROOT / "README.md", *DOCS.rglob("*.md")]:
        for target in re.findall(r"!\[[^\]]*\]\(([^)]+)\)", page.read_text()):
            assert (page.parent / target).is_file(), f"{page.name}: image {target} missing"


@pytest.mark.slow
def test_first_identification_runs_as_written(tmp_path):
    text = (DOCS / "getting-started.md").read_text()
    start = text.index("## A first identification")
    blocks = [b for b in code_blocks(text[start : text.index("\n## ", start + 3)])]
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    # `dynid` and `python` as the docs write them, run by this interpreter on this checkout.
    for name, command in (("dynid", "-m dynid"), ("python", "")):
        shim = bin_dir / name
        shim.write_text(f'#!/bin/sh\nexec {shlex.quote(sys.executable)} {command} "$@"\n')
        shim.chmod(0o755)
    work = tmp_path / "work"
    work.mkdir()
    env = dict(os.environ, PATH=f"{bin_dir}{os.pathsep}{os.environ['PATH']}")
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT / "src"), env.get("PYTHONPATH", "")])
    for lang, code in blocks:
        argv = {"bash": ["bash", "-euo", "pipefail", "-c", code], "python": ["python", "-c", code]}
        if lang not in argv:
            continue
        done = subprocess.run(argv[lang], cwd=work, env=env, capture_output=True, text=True)
        assert done.returncode == 0, f"{code}\n{done.stderr[-2000:]}"
    for made in ("ur5_wrong.urdf", "train.csv", "held_out.csv", "ur5_identified.urdf",
                 "report.json", "plots/torque_fit.png", "replay.csv", "compare.html"):  # fmt: skip
        assert (work / made).is_file(), made
    # The page quotes the held-out error of this run.
    quoted = float(re.search(r"predicts them within\s+([\d.]+) %", text).group(1))
    measured = json.loads((work / "report.json").read_text())["validation_total"]
    assert measured["relative_rms"] * 100 == pytest.approx(quoted, rel=0.25)
