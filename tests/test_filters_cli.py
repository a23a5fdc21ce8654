"""``dynid filters``: the paper's numbers on stdout, JSON and the two figures, errors."""

import contextlib
import io
import json

import pytest

from dynid.cli import main

PNG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def run_once(tmp_path_factory):
    out = tmp_path_factory.mktemp("filters")
    figs = out / "figs"  # created by the command
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(
            [
                "filters",
                "--plots",
                str(figs),
                "--json",
                str(out / "filters.json"),
                "--duration",
                "3",
            ]
        )
    return code, stdout.getvalue(), out


@pytest.mark.slow
def test_prints_the_paper_approximation_errors_and_the_table(run_once):
    code, text, _ = run_once
    assert code == 0
    # Paper, section "Regressive Differential Filters": 0.0533604 %, 0.0442875 %, 3.11234 %,
    # 2.84098 %, printed for dynid and for the paper side by side.
    for value in ("0.0533604 %", "0.0442875 %", "3.11234 %", "2.84098 %"):
        assert text.count(value) == 2
    assert "finite-difference" in text and "regressive-harris(M=75,n=4)" in text
    assert "butterworth(10Hz)+central" in text and "Definitions:" in text


def test_json_holds_every_number(run_once):
    _, _, out = run_once
    data = json.loads((out / "filters.json").read_text())
    assert data["approximation_errors"]["dynid"][2] == pytest.approx(0.0311234, rel=1e-6)
    rows = {r["filter_name"]: r for r in data["differentiation"]["rows"]}
    assert rows["finite-difference"]["rel_rms"] > 0.2
    assert rows["regressive-harris(M=75,n=4)"]["rel_rms"] < 2e-4
    assert data["differentiation"]["duration"] == pytest.approx(3.0)


def test_writes_both_figures_as_png(run_once):
    _, _, out = run_once
    for name in ("fig1_frequency_response.png", "fig2_boundary_effect.png"):
        data = (out / "figs" / name).read_bytes()
        assert data.startswith(PNG) and len(data) > 20_000
    assert sorted(p.name for p in (out / "figs").iterdir()) == [
        "fig1_frequency_response.png",
        "fig2_boundary_effect.png",
    ]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--json", "{tmp}/missing/out.json"], "does not exist; create it first"),
        (["--plots", "{tmp}/a_file"], "exists and is not a directory"),
        (["--duration", "0.1"], "--duration must be at least 1 s"),
    ],
)
def test_bad_arguments_give_one_line_and_exit_code_2(tmp_path, capsys, args, message):
    (tmp_path / "a_file").write_text("keep me")
    code = main(["filters", *[a.format(tmp=tmp_path) for a in args]])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err and err.count("\n") == 1 and err.startswith("dynid filters: error:")
    assert (tmp_path / "a_file").read_text() == "keep me"
    assert not (tmp_path / "missing").exists()
