"""Base parameters: structural rank on the bundled arm and a column of rounding noise."""

import numpy as np

from dynid import load_robot
from dynid.identify.base import base_parameters, structural_regressor
from dynid.parametrization import StandardInertial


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
