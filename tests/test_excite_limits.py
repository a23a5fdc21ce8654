"""The limits of a design and the choice of its frequencies (dynid.excite.limits, .frequencies)."""

from __future__ import annotations

import numpy as np
import pytest

from dynid import load_robot
from dynid.exceptions import ConstraintError, InputError
from dynid.excite import DEFAULT_MARGIN, DEFAULT_SPAN
from dynid.excite.frequencies import design_frequencies
from dynid.excite.limits import Limits, design_limits, per_joint_values


@pytest.fixture(scope="module")
def arm4():
    return load_robot("arm4")


def test_default_limits_are_the_urdf_less_the_margin(arm4):
    lim = design_limits(arm4)
    np.testing.assert_array_equal(lim.joint_lower, arm4.lower)
    np.testing.assert_allclose(lim.lower, arm4.lower + DEFAULT_MARGIN)
    np.testing.assert_allclose(lim.upper, arm4.upper - DEFAULT_MARGIN)
    np.testing.assert_allclose(lim.span, np.minimum(DEFAULT_SPAN, lim.upper - lim.lower))
    np.testing.assert_allclose(lim.velocity, arm4.velocity_limit)
    np.testing.assert_allclose(lim.torque, 0.8 * arm4.effort_limit)
    assert np.all(np.isinf(lim.acceleration))


def test_a_centre_fixes_the_span_window_inside_the_range(arm4):
    # A centre 0.2 rad inside the upper margin: the 1 rad window is shifted into the range.
    top = arm4.upper[1] - DEFAULT_MARGIN
    lim = design_limits(arm4, Limits(span={"joint2": 1.0}, center={"joint2": top - 0.2}))
    assert lim.upper[1] == pytest.approx(top) and lim.lower[1] == pytest.approx(top - 1.0)
    lim = design_limits(arm4, Limits(span=[1.0, 1.0, 1.0, 1.0], center=[0.0, 0.0, 0.0, 0.0]))
    np.testing.assert_allclose(lim.lower, -0.5)
    np.testing.assert_allclose(lim.upper, 0.5)


def test_a_range_wider_than_a_turn_is_cut_to_the_turn():
    ur5 = load_robot("ur5")
    lim = design_limits(ur5)
    mid = 0.5 * (ur5.lower + ur5.upper)
    wide = ur5.upper - ur5.lower - 2 * DEFAULT_MARGIN > 2 * np.pi
    assert wide.any()
    np.testing.assert_allclose(lim.lower[wide], mid[wide] - np.pi)
    np.testing.assert_allclose(lim.upper[wide], mid[wide] + np.pi)
    # ... unless a wider span is asked for (inf: the whole range).
    lim = design_limits(ur5, Limits(span=np.inf))
    np.testing.assert_allclose(lim.lower, ur5.lower + DEFAULT_MARGIN)


def test_limit_errors_name_the_joint(arm4):
    with pytest.raises(ConstraintError, match="span 6 rad of joint joint2") as info:
        design_limits(arm4, Limits(span={"joint2": 6.0}))
    assert info.value.joint == "joint2"
    with pytest.raises(InputError, match="unknown joint 'elbow'"):
        design_limits(arm4, Limits(margin={"elbow": 0.1}))
    with pytest.raises(InputError, match="one per joint"):
        design_limits(arm4, Limits(margin=[0.1, 0.2]))
    with pytest.raises(InputError, match="torque noise: no value for joint 'joint2'"):
        per_joint_values("torque noise", {"joint2": None}, arm4, 0.05)
    with pytest.raises(InputError, match="two finite numbers"):
        design_limits(arm4, Limits(position_limits={"joint1": (0.0, np.inf)}))


def test_default_frequencies_give_whole_periods_of_at_most_ten_seconds():
    # 20 s: two periods of 10 s; 25 s: three of 8.33 s; both with harmonic 6 inside 4.41 Hz.
    assert design_frequencies(20.0, 6, None, None, 4.41, "f") == (pytest.approx(0.1), 4.41)
    assert design_frequencies(25.0, 6, None, None, 4.41, "f")[0] == pytest.approx(3 / 25)
    # A narrow bandwidth lowers the number of periods: 6 × 2/20 Hz > 0.5 Hz.
    assert design_frequencies(20.0, 6, None, 0.5, 4.41, "f")[0] == pytest.approx(0.05)
    with pytest.raises(ConstraintError, match="does not divide the duration"):
        design_frequencies(10.0, 6, 0.15, None, 4.41, "f")
    with pytest.raises(ConstraintError, match="beyond the accurate passband of f"):
        design_frequencies(10.0, 6, None, 5.0, 4.41, "f")
