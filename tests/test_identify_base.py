"""Base parameters: structural rank on the bundled arm and a column of rounding noise."""

import numpy as np
import pytest

from dynid import load_robot
from dynid.identification.base import base_parameters, structural_regressor
from dynid.model.parametrization import StandardInertial


def test_a_column_of_rounding_noise_is_not_a_base_parameter():
    # arm4's link2.my never acts (its column is ~1e-15 from rounding): once scaled to unit norm it
    # looked independent, and a noise column made every condition number of arm4 meaningless.
    robot = load_robot("arm4")
    names = StandardInertial(robot).names
    y = structural_regressor(robot.model)
    assert np.linalg.norm(y[:, names.index("link2.my")]) < 1e-12 * np.linalg.norm(y, axis=0).max()
    base = base_parameters(y, names)
    assert "link2.my" not in [names[i] for i in base.independent]
    assert base.rank == np.linalg.matrix_rank(y, tol=1e-8 * np.linalg.norm(y, 2)) == 22
    pi = np.random.default_rng(0).standard_normal(len(names))
    np.testing.assert_allclose(y @ pi, base.columns(y) @ base.from_standard(pi), atol=1e-9)


def test_torque_error_of_base_parameters():
    # ‖Y_b (β - β_true)‖ / ‖Y_b β_true‖ is the relative error of the torques Y π themselves.
    robot = load_robot("arm4")
    names = StandardInertial(robot).names
    y = structural_regressor(robot.model)
    base = base_parameters(y, names)
    pi = StandardInertial(robot).from_model(robot.model)
    other = pi * np.random.default_rng(1).uniform(0.9, 1.1, pi.size)
    expected = np.linalg.norm(y @ (other - pi)) / np.linalg.norm(y @ pi)
    assert base.torque_error(y, base.from_standard(other), pi) == pytest.approx(expected, rel=1e-9)
    assert base.torque_error(y, base.from_standard(pi), pi) == 0.0
