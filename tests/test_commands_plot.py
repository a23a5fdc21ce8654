"""``dynid plot`` with a robot: joints the log lacks are removed with --lock."""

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
