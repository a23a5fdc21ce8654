"""End to end: a 1 kHz log with a real torque-sensor arm's timing faults, identified with defaults.

The faults of the issue's research-arm log: stamps jittered and dropped (steps of 0.7-8.8 ms),
~6 % stale samples (the previous sample republished whole). Reference: the true UR5 model; the
log is its PD-controlled motion, its states interpolated (quintic spline of the 1 kHz truth) at
the faulty stamps, then measured. Before this, the default gap rule cut such a log into
hundreds of pieces and the model was worse than the input URDF.
"""

import numpy as np
import pytest
import scipy.interpolate

from dynid import identify_robot, load_robot
from dynid.dynamics.rigid import inverse_dynamics
from dynid.logs import Log
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import write_identified_urdf
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

ENCODER = 2 * np.pi / 2**19  # [rad]


def faulty(log: Log, seed: int, stale_share: float = 0.06) -> tuple[Log, int]:
    """``log`` resampled at jittered stamps with dropouts and stale samples; their count."""
    rng = np.random.default_rng(seed)
    k = np.arange(int(log.t[-1] / 1e-3) - 1)
    t = (k + rng.uniform(-0.3, 0.3, k.size)) * 1e-3
    keep = np.ones(k.size, dtype=bool)
    for s in rng.choice(k.size - 20, int(0.01 * k.size), replace=False):
        keep[s + 10 : s + 10 + int(rng.integers(1, 8))] = False  # steps up to ~8.8 ms
    t = np.clip(t[keep], 0.0, log.t[-1])
    spline = scipy.interpolate.make_interp_spline(log.t, np.hstack([log.q_true, log.tau_true]), 5)
    values = spline(t)
    q = np.round(values[:, : log.n_joints] / ENCODER) * ENCODER
    tau = values[:, log.n_joints :] + rng.normal(0.0, 0.05, (t.size, log.n_joints))
    both = np.hstack([q, tau])
    stale = 0
    i = 5
    while i < t.size - 5:
        i += int(rng.geometric(stale_share))
        if i < t.size - 5:
            both[i] = both[i - 1]  # the driver republishes its last sample
            stale += 1
            i += 1
    n = log.n_joints
    return Log(
        t=t, joint_names=log.joint_names, q=both[:, :n], tau=both[:, n:], source="arm.csv"
    ), stale


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    truth = load_robot("ur5")
    exact = Measurement(bits=0, noise=0.0)
    logs = {}
    for name, seed in (("train", 3), ("held", 4)):
        sp = default_setpoint(truth, "fourier", 20.0, seed=seed)
        logs[name] = simulate(truth, sp, 20.0, measurement=exact, seed=seed)
    tmp = tmp_path_factory.mktemp("real")
    urdf = tmp / "perturbed.urdf"
    write_identified_urdf(truth.model_path, urdf, truth, perturb_bodies(truth.model, seed=5))
    return truth, logs, urdf, tmp


def model_error(urdf, held) -> float:
    robot = load_robot(urdf)
    tau = inverse_dynamics(robot.model, robot.model.createData(), held.q_true, held.dq, held.ddq)
    return float(np.linalg.norm(tau - held.tau_true) / np.linalg.norm(held.tau_true))


@pytest.mark.slow
def test_jittered_stale_1khz_log_is_repaired_not_fragmented(case):
    _, logs, urdf, tmp = case
    train, injected = faulty(logs["train"], seed=0)
    steps = np.diff(train.t)
    assert steps.max() > 7e-3 and steps.min() < 0.8e-3 and injected > 0.05 * train.n_samples
    out = tmp / "identified.urdf"
    report = identify_robot(urdf, [train], out=out)
    quality = report.data_quality[0]
    assert quality.gaps == 0 and quality.segments_kept == 1  # one piece, not hundreds
    # Every injected stale sample that differs from a real measurement is found (a few repeat a
    # value within the encoder's resolution and are harmless either way).
    assert 0.9 * injected <= quality.stale <= injected
    assert report.samples_used == pytest.approx(1.0)
    identified = model_error(out, logs["held"])
    before = model_error(urdf, logs["held"])
    print(f"held-out model error: identified {100 * identified:.4f} %, input {100 * before:.2f} %")
    assert identified < 0.01 * before
    assert report.self_check is not None and report.self_check.passed
