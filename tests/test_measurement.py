"""Measurement model: A/D quantisation and Gaussian noise (paper, "Identification and Measurement
Noise": 16-bit converter, random plus quantisation noise)."""

import math
import warnings

import numpy as np
import pytest

from dynid import load_robot
from dynid.exceptions import DynidWarning, InputError
from dynid.simulation.measurement import Measurement


@pytest.fixture
def arm4():
    return load_robot("arm4")


def signals(robot, k=20000, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.uniform(-2.5, 2.5, (k, robot.nq))
    tau = rng.uniform(-0.9, 0.9, (k, robot.nq)) * robot.effort_limit
    return q, tau


def test_exact_measurement_returns_the_truth(arm4):
    q, tau = signals(arm4, 100)
    m = Measurement(bits=0, noise=0.0)
    assert m.is_exact and Measurement.exact() == m
    qm, taum, info = m.apply(arm4, q, tau)
    np.testing.assert_array_equal(qm, q)
    np.testing.assert_array_equal(taum, tau)
    assert info["position_saturated"] == [0, 0, 0, 0]


def test_16_bit_quantisation_without_noise(arm4):
    q, tau = signals(arm4)
    qm, taum, info = Measurement(bits=16, noise=0.0).apply(arm4, q, tau)
    lsb_q = 2 * math.pi / 2**16
    lsb_tau = 2 * arm4.effort_limit / 2**16  # default range: ± effort limit
    np.testing.assert_allclose(info["position_lsb"], lsb_q)
    np.testing.assert_allclose(info["torque_lsb"], lsb_tau)
    # On the converter grid, and within half an LSB of the truth (rounding).
    codes = (qm + math.pi) / lsb_q
    np.testing.assert_allclose(codes, np.rint(codes), atol=1e-6)
    assert np.all(np.abs(qm - q) <= lsb_q / 2 + 1e-15)
    assert np.all(np.abs(taum - tau) <= lsb_tau / 2 * (1 + 1e-12))
    # Uniform rounding error: variance LSB²/12.
    assert np.std(qm - q) / lsb_q == pytest.approx(1 / math.sqrt(12), rel=0.03)


def test_noise_in_lsb_adds_to_quantisation_noise(arm4):
    q, tau = signals(arm4, 50000)
    qm, taum, info = Measurement(bits=16, noise=1.0).apply(arm4, q, tau, rng=3)
    lsb = np.array(info["torque_lsb"])
    # Total error: Gaussian σ = 1 LSB plus uniform rounding, variance 1 + 1/12 LSB².
    ratio = np.std(taum - tau, axis=0) / lsb
    np.testing.assert_allclose(ratio, math.sqrt(1 + 1 / 12), rtol=0.03)
    assert np.abs(np.mean(taum - tau, axis=0) / lsb).max() < 0.03
    # Seeded: the same seed gives the same measurement, another seed another.
    again = Measurement(bits=16, noise=1.0).apply(arm4, q, tau, rng=3)
    np.testing.assert_array_equal(again[0], qm)
    other = Measurement(bits=16, noise=1.0).apply(arm4, q, tau, rng=4)
    assert not np.array_equal(other[0], qm)


def test_noise_in_units_without_quantisation(arm4):
    q, tau = signals(arm4, 50000)
    m = Measurement(bits=0, noise=0.0, position_noise=1e-3, torque_noise=0.5)
    qm, taum, _ = m.apply(arm4, q, tau, rng=1)
    np.testing.assert_allclose(np.std(qm - q, axis=0), 1e-3, rtol=0.03)
    np.testing.assert_allclose(np.std(taum - tau, axis=0), 0.5, rtol=0.03)


def test_saturation_clips_and_warns(arm4):
    q = np.zeros((10, 4))
    q[3, 2] = 4.0  # beyond π
    tau = np.zeros((10, 4))
    with pytest.warns(DynidWarning, match=r"position converter saturated: joint3 \(1\)"):
        qm, _, info = Measurement(bits=12, noise=0.0).apply(arm4, q, tau)
    assert info["position_saturated"] == [0, 0, 1, 0]
    assert qm[3, 2] == pytest.approx(math.pi - 2 * math.pi / 2**12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Measurement(bits=12, noise=0.0, position_range=(-5, 5)).apply(arm4, q, tau)


def test_ranges_per_joint_and_from_limits(arm4):
    ranges = [(-1, 1), (-2, 2), (-3, 3), (-4, 4)]
    res = Measurement(bits=8, position_range=ranges).resolve(arm4)
    np.testing.assert_allclose(res["position_lsb"], [2 / 256, 4 / 256, 6 / 256, 8 / 256])
    res = Measurement(bits=8, position_range=None).resolve(arm4)
    np.testing.assert_allclose(res["position_range"][1], [-2.6, 2.6])


def test_joints_without_effort_limit_use_the_data(arm4):
    arm4.model.effortLimit = np.zeros(4)  # URDF effort="0"
    q, tau = signals(load_robot("arm4"), 100)
    res = Measurement().resolve(arm4, tau)
    np.testing.assert_allclose(res["torque_range"][:, 1], 1.25 * np.abs(tau).max(axis=0))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Measurement().apply(arm4, q, tau)


def test_bad_settings_are_refused():
    with pytest.raises(InputError, match="needs bits > 0"):
        Measurement(bits=0, noise=1.0)
    with pytest.raises(InputError, match="bits must be an integer"):
        Measurement(bits=-1)
    with pytest.raises(InputError, match="noise must be finite"):
        Measurement(noise=-1.0)
    with pytest.raises(InputError, match="lo < hi"):
        Measurement(position_range=(1.0, -1.0)).resolve(load_robot("arm4"))
