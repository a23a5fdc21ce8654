"""The designed trajectory as CSV (dynid.excite.trajectory_csv): a set-point and a log."""

from __future__ import annotations

import numpy as np
import pytest

from dynid import load_robot, read_log
from dynid.dynamics.rigid import inverse_dynamics
from dynid.excite import Search, Series, design_excitation, write_trajectory
from dynid.simulation.control import PD
from dynid.simulation.setpoints import TrajectorySetpoint
from dynid.simulation.simulator import simulate


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


@pytest.fixture(scope="module")
def design(arm4):
    """Any design will do: 3 harmonics of 0.1 Hz over 10 s, one short start, no baseline."""
    return design_excitation(
        arm4, 10.0, series=Series(harmonics=3),
        search=Search(starts=1, screen=4, max_iterations=10, baseline=0, seed=1),
    )  # fmt: skip


def test_csv_is_read_by_simulate_and_by_read_log(tmp_path, arm4, design):
    path = write_trajectory(design, tmp_path / "traj.csv", arm4, dt=0.01)
    header = path.read_text().splitlines()[0].split(",")
    joints = list(arm4.joint_names)
    assert header == ["t"] + [f"{p}{j}" for p in ("q_", "dq_", "ddq_", "tau_") for j in joints]
    sp = design.setpoint
    traj = TrajectorySetpoint.from_csv(path, arm4.joint_names)
    assert traj.duration == pytest.approx(10.0) and traj.describe()["interpolation"] == "quintic"
    # Quintic Hermite through exact q, q̇, q̈: between samples it matches the series closely.
    t = np.linspace(0, 10, 1237)
    np.testing.assert_allclose(traj.position(t), sp.position(t), atol=1e-8)
    log = read_log(path)  # also a dynid log, for dynid view / plot
    np.testing.assert_allclose(log.q, sp.position(log.t), atol=1e-10)
    np.testing.assert_allclose(
        log.tau, inverse_dynamics(arm4.model, arm4.data, log.q, log.dq, log.ddq), rtol=1e-9,
        atol=1e-8,
    )  # fmt: skip
    run = simulate(arm4, traj, 1.0, controller=PD(natural_frequency=25, gravity_feedforward=True))
    assert run.n_samples == 1001


def test_without_a_robot_there_is_no_torque_and_the_default_step_is_the_designs(tmp_path, design):
    path = write_trajectory(design, tmp_path / "traj.csv")
    lines = path.read_text().splitlines()
    assert not any(c.startswith("tau_") for c in lines[0].split(","))
    assert len(lines) == 1 + round(design.duration / design.dt) + 1
