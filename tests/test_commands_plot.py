"""``dynid plot`` with a robot: joints the log lacks are removed with --lock."""

import sys

import numpy as np
import pytest

from dynid.cli import main
from dynid.logs import Log, write_log


def arm4_log_without_joint4(path):
    t = np.arange(200) * 1e-3
    q = np.column_stack([np.sin(t), 0.5 * np.cos(t), 0.1 * t])
    log = Log(t=t, joint_names=("joint1", "joint2", "joint3"), q=q, tau=10 * q)
    return write_log(log, path)


@pytest.mark.slow
def test_lock_removes_the_joint_the_log_lacks(tmp_path, capsys):
    log = arm4_log_without_joint4(tmp_path / "log.csv")
    out = tmp_path / "plots"
    out.mkdir()
    assert main(["plot", str(log), "--out", str(out), "--urdf", "arm4"]) == 2
    assert "joint4" in capsys.readouterr().err
    assert main(["plot", str(log), "--out", str(out), "--urdf", "arm4", "--lock", "joint4=0"]) == 0
    assert (out / "waveforms.png").stat().st_size > 0


def test_lock_without_a_robot_is_refused(tmp_path, capsys):
    log = arm4_log_without_joint4(tmp_path / "log.csv")
    assert main(["plot", str(log), "--out", str(tmp_path), "--lock", "joint4=0"]) == 2
    err = capsys.readouterr().err
    assert "--lock removes joints of the robot: give it with --urdf" in err
    assert err.count("\n") == 1


@pytest.mark.slow
def test_a_missing_output_directory_is_created_with_its_parents(tmp_path, capsys):
    log = arm4_log_without_joint4(tmp_path / "log.csv")
    out = tmp_path / "new" / "plots"
    assert main(["plot", str(log), "--out", str(out)]) == 0
    assert (out / "waveforms.png").stat().st_size > 0
    assert capsys.readouterr().out == f"dynid plot: wrote {out / 'waveforms.png'}\n"


def test_an_output_that_is_a_file_is_refused(tmp_path, capsys):
    log = arm4_log_without_joint4(tmp_path / "log.csv")
    assert main(["plot", str(log), "--out", str(log)]) == 2
    assert capsys.readouterr().err == f"dynid plot: error: {log}: --out must be a directory\n"


def test_without_matplotlib_one_line_names_the_extra(tmp_path, monkeypatch, capsys):
    import dynid.cli.plot
    from dynid._util.optional import optional_import

    for name in ("matplotlib", "matplotlib.figure"):  # as if it were not installed
        monkeypatch.setitem(sys.modules, name, None)
    missing = optional_import("matplotlib.figure", "plots", "plots need matplotlib")
    monkeypatch.setattr(dynid.cli.plot, "figure", missing)
    log = arm4_log_without_joint4(tmp_path / "log.csv")
    out = tmp_path / "plots"
    assert main(["plot", str(log), "--out", str(out)]) == 2
    assert capsys.readouterr().err == (
        'dynid plot: error: plots need matplotlib: pip install "dynid[plots]"\n'
    )
    assert not out.exists()
