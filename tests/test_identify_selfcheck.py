"""The self-check of ``dynid identify``: never write a model that predicts worse than the input.

Reference: the bundled arm4 (the paper's arm) simulated under PD control; its true URDF as the
input, so that an identification from corrupted torques is worse than the input by construction.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import replace

import numpy as np
import pytest

from dynid.cli import main
from dynid.filters import RegressionFilter
from dynid.identification.samples import support
from dynid.logs import Log, write_log
from dynid.model.robot import bundled_model_path, load_robot
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.identify import HOLD_OUT_SHARE, _hold_out

FILTER = "harris:200:6"


@pytest.fixture(scope="module")
def logs():
    robot = load_robot("arm4")
    out = {}
    for seed in (0, 1):
        sp = default_setpoint(robot, "fourier", 4.0, seed=seed)
        out[seed] = simulate(robot, sp, 4.0, seed=seed)
    return out


@pytest.fixture
def case(tmp_path, logs):
    shutil.copy(bundled_model_path("arm4"), tmp_path / "arm4.urdf")
    write_log(logs[1], tmp_path / "val.csv")
    return tmp_path


def identify(capsys, case, train: Log, *extra):
    write_log(train, case / "train.csv")
    argv = [
        "identify",
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--out",
        str(case / "out.urdf"),
        "--report",
        str(case / "report.json"),
        "--filter",
        FILTER,
        *extra,
    ]
    code = main(argv)
    captured = capsys.readouterr()
    report = json.loads((case / "report.json").read_text())
    return code, captured.out, captured.err, report


def test_true_model_from_good_logs_passes(capsys, case, logs):
    code, out, err, report = identify(capsys, case, logs[0], "--validate", str(case / "val.csv"))
    assert code == 0, err
    check = report["self_check"]
    assert check["passed"] and check["held_out"] == "the --validate logs"
    assert "self-check passed" in out
    assert (case / "out.urdf").exists()


@pytest.mark.slow
def test_a_model_worse_than_the_input_is_refused_unless_forced(capsys, case, logs):
    # Joint 2's torque sensor reads 20 % low in the training log only: the identified model
    # learns it, the true input URDF does not, and the correct held-out log tells them apart.
    tau = logs[0].tau.copy()
    tau[:, 1] *= 0.8
    bad = replace(logs[0], tau=tau)
    code, out, err, report = identify(capsys, case, bad, "--validate", str(case / "val.csv"))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "worse than the input model" in lines[0] and "--force" in lines[0]
    assert not (case / "out.urdf").exists()
    check = report["self_check"]
    assert not check["passed"]
    assert check["identified_relative_rms"] > check["input_relative_rms"]
    assert "model" not in report["outputs"]
    assert "self-check FAILED" in out  # the report is printed before the error
    code, _, err, report = identify(
        capsys, case, bad, "--validate", str(case / "val.csv"), "--force"
    )
    assert code == 0, err
    assert (case / "out.urdf").exists() and report["self_check"]["forced"]


def test_without_validation_a_held_out_block_of_the_training_log_is_scored(capsys, case, logs):
    code, _, err, report = identify(capsys, case, logs[0])
    assert code == 0, err
    check = report["self_check"]
    assert check["passed"] and "last 20 % of the training samples" in check["held_out"]
    assert check["identified_relative_rms"] < check["input_relative_rms"] * 1.01


@pytest.mark.slow
def test_a_poor_training_fit_is_refused(capsys, case, logs):
    # Torques that are mostly noise: no rigid-body model explains them.
    rng = np.random.default_rng(0)
    noisy = replace(
        logs[0], tau=logs[0].tau + rng.normal(0.0, 3 * logs[0].tau.std(), logs[0].tau.shape)
    )
    code, _, _, report = identify(capsys, case, noisy, "--validate", str(case / "val.csv"))
    assert code == 2
    assert not (case / "out.urdf").exists()
    assert report["self_check"]["refusal"]


def test_hold_out_takes_the_end_of_the_longest_segment():
    def seg(n, name):
        t = np.arange(n) * 1e-3
        return Log(t=t, joint_names=("a",), q=t[:, None], tau=t[:, None], source=name)

    rest, block = _hold_out([seg(1000, "a"), seg(4000, "b")], HOLD_OUT_SHARE, 100)
    assert block.source == "b" and block.n_samples == 1000
    assert [s.n_samples for s in rest] == [1000, 3000]
    assert block.t[0] == rest[1].t[-1] + 1e-3
    need = support(RegressionFilter(200, 6, dt=1e-3), 1e-3) + 1
    assert _hold_out([seg(1500, "a")], HOLD_OUT_SHARE, need) is None
