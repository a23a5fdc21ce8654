"""Acceptance of ``identify_robot`` (issue 5 §3): perturbed URDF in, held-out torques predicted.

Each robot is simulated by :func:`dynid.simulation.simulator.simulate` on a Fourier set-point
(default excitation, seed 1 for training, seed 2 for the held-out log), measured with encoder-like
quantisation of the positions (18 bits over [−π, π): 2^18 counts per turn) and Gaussian torque
noise σ = 0.05 N·m (then 18-bit quantisation over ± the effort limit). The input URDF has every
body's inertial parameters perturbed: masses ±30 %, centres of mass ±2 cm, each element of the
inertia about the centre of mass ±40 % (redrawn until physical). The identified URDF (automatic
filter, physically consistent method) must predict the held-out torques with an overall
relative RMS error ≤ 0.2 % and ≤ 5 % on the worst joint.

Two comparisons are checked, both on the held-out log:

(a) the report's: torques predicted from the held-out positions through the chosen filter
    against the noise-free torques through the same filter (output 0), on the samples the
    identification would use (edges trimmed, decimated). It includes the filter's own error on
    the held-out positions: the true parameters do not reach 0 there.
(b) the written URDF alone: Pinocchio's RNEA with the identified URDF along the held-out true
    motion (q, q̇, q̈ of the simulator) against the true torques, every sample.

``pytest tests/test_identify_acceptance.py -s`` prints the figures the README quotes.
"""

from __future__ import annotations

import numpy as np
import pytest

from dynid import identify_robot, load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.logs import prepare_logs, write_log
from dynid.logs.formats.rosbag import write_rosbag
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate
from dynid.workflow.identify import WrittenModels, series

GOAL_OVERALL = 0.002
GOAL_WORST = 0.05
MEASUREMENT = Measurement(bits=18, noise=0.0, position_noise=0.0, torque_noise=0.05)
FINGERS = {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0}


def perturbed_bodies(model, seed: int) -> np.ndarray:
    """Body parameters with masses ±30 %, COM ±2 cm, inertia elements ±40 % (physical)."""
    return perturb_bodies(model, seed=seed)


class Case:
    """A robot, its training and held-out logs on disk, and the perturbed URDF."""

    def __init__(self, directory, name: str, duration: float, lock=None) -> None:
        self.name, self.lock = name, lock
        self.truth = load_robot(name, lock=lock)
        self.logs = {}
        for seed, tag in ((1, "train"), (2, "val")):
            sp = default_setpoint(self.truth, "fourier", duration, seed=seed)
            log = simulate(self.truth, sp, duration, measurement=MEASUREMENT, seed=seed)
            self.logs[tag] = log
            write_log(log, directory / f"{tag}.npz")
        self.train, self.val = directory / "train.npz", directory / "val.npz"
        self.urdf = directory / "perturbed.urdf"
        bodies = perturbed_bodies(self.truth.model, seed=5)
        write_identified_urdf(self.truth.model_path, self.urdf, self.truth, bodies)
        self.out = directory / "identified.urdf"

    def model_only(self, urdf) -> tuple[float, np.ndarray]:
        """Comparison (b): relative RMS overall and per joint of the URDF along the true motion."""
        robot = load_robot(urdf, lock=self.lock)
        v = self.logs["val"]
        tau = inverse_dynamics(robot.model, robot.model.createData(), v.q_true, v.dq, v.ddq)
        err = np.sqrt(np.mean((tau - v.tau_true) ** 2, axis=0))
        ref = np.sqrt(np.mean(v.tau_true**2, axis=0))
        return float(np.sqrt(np.sum(err**2) / np.sum(ref**2))), err / ref

    def floor(self, report) -> tuple[float, np.ndarray]:
        """Comparison (a) with the TRUE parameters: the filter's own share of the error."""
        segments = list(prepare_logs([self.logs["val"]], self.truth))
        models = WrittenModels(input=self.truth, full=self.truth)
        s = series(models, segments, report.result.filter)
        err = np.sqrt(np.mean((s.truth - s.predicted) ** 2, axis=0))
        ref = np.sqrt(np.mean(s.truth**2, axis=0))
        return float(np.sqrt(np.sum(err**2) / np.sum(ref**2))), err / ref


def check(case: Case, report, label: str, out=None) -> None:
    val = report.validation_total
    a, a_joint = val.truth_relative_rms, val.truth_nrmse
    a0, a0_joint = val.prior_truth_relative_rms, val.prior_truth_nrmse
    b, b_joint = case.model_only(case.out if out is None else out)
    b0, b0_joint = case.model_only(case.urdf)
    floor, floor_joint = case.floor(report)
    pct = np.array2string(100 * a_joint, precision=3, separator=", ")
    print(
        f"\n{label}: filter {report.result.filter_name}, identified in "
        f"{report.result.seconds:.2f} s"
        f"\n  (a) filtered: identified {100 * a:.4f} % (worst {100 * np.max(a_joint):.3f} %), "
        f"perturbed URDF {100 * a0:.2f} % (worst {100 * np.max(a0_joint):.1f} %), true "
        f"parameters {100 * floor:.4f} % (worst {100 * np.max(floor_joint):.3f} %)"
        f"\n      per joint {pct} %"
        f"\n  (b) URDF along the true motion: identified {100 * b:.4f} % (worst "
        f"{100 * np.max(b_joint):.3f} %), perturbed URDF {100 * b0:.2f} % (worst "
        f"{100 * np.max(b0_joint):.1f} %)"
    )
    assert report.physically_consistent
    # The perturbation matters: the input URDF is far off (the contrast the README quotes).
    assert a0 > 0.05 and b0 > 0.05
    for overall, per_joint in ((a, a_joint), (b, b_joint)):
        assert overall <= GOAL_OVERALL
        assert np.max(per_joint) <= GOAL_WORST


@pytest.fixture(scope="module")
def ur5(tmp_path_factory):
    return Case(tmp_path_factory.mktemp("ur5"), "ur5", 30.0)


@pytest.mark.slow
def test_ur5_perturbed_urdf_identified_predicts_held_out_torques(ur5):
    report = identify_robot(ur5.urdf, [ur5.train], validate=[ur5.val], out=ur5.out)
    check(ur5, report, "UR5, NPZ log (30 s)")
    # The lightest wrist joint (wrist_3, τ RMS ≈ 0.07 N·m, about the torque noise σ) included.
    assert report.validation_total.truth_nrmse[-1] <= GOAL_WORST


@pytest.mark.slow
def test_ur5_from_a_ros2_mcap_bag(ur5, tmp_path):
    bag = tmp_path / "train_bag"
    write_rosbag(ur5.logs["train"], bag, storage="mcap")
    out = tmp_path / "identified.urdf"
    report = identify_robot(ur5.urdf, [bag], validate=[ur5.val], out=out)
    check(ur5, report, "UR5, ROS 2 MCAP bag of the same log", out=out)
    # The bag holds the same samples (stamps in ns, float64 values): the same estimate.
    npz = identify_robot(ur5.urdf, [ur5.train], filter=report.result.filter)
    np.testing.assert_allclose(report.result.theta, npz.result.theta, rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_arm4(tmp_path):
    case = Case(tmp_path, "arm4", 30.0)
    report = identify_robot(case.urdf, [case.train], validate=[case.val], out=case.out)
    check(case, report, "arm4 (30 s)")


@pytest.mark.slow
def test_panda_seven_arm_joints_fingers_locked(tmp_path):
    # At 30 s the lightest joint (panda_joint7, τ RMS 0.025 N·m, half the noise σ) reaches
    # 5.1 % in comparison (a), whose floor with the true parameters is itself 4.7 %; 60 s of
    # log halves the noise share (measured: 4.3 %, floor 3.9 %).
    case = Case(tmp_path, "panda", 60.0, lock=FINGERS)
    report = identify_robot(
        load_robot(case.urdf, lock=FINGERS), [case.train], validate=[case.val], out=case.out
    )
    assert report.joint_names == tuple(f"panda_joint{i}" for i in range(1, 8))
    check(case, report, "Panda, 7 arm joints, fingers locked (60 s)")
