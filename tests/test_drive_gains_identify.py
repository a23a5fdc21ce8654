"""identify_drive_gains: drive gains from the same robot with and without a known payload.

The simulated robot is UR5 with viscous and Coulomb joint friction; the loaded robot is a copy
of its URDF with a payload link fixed to ``tool0`` (COM off every axis, rotated inertia), which
Pinocchio merges into the wrist_3 body. Its currents are the simulated joint torques divided by
known drive gains (8.5–10.7 N·m/A), plus a per-joint offset and white noise; positions carry
encoder-like noise. The gains must come back within 1 %. The UR10e runs of Mamedov et al. (a
2.805 kg load, their ``estimate_drive_gains.m``) are used when the dataset is present.
"""

import json
import os
import runpy
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from lxml import etree

from dynid import identify_robot, load_robot
from dynid.cli import main as dynid
from dynid.cli.gains import DEFAULT_TERMS as CLI_TERMS
from dynid.exceptions import InputError, LogFormatError, ModelError
from dynid.identification import DriveGains, identify_drive_gains
from dynid.identification.gains import DEFAULT_TERMS, payload_transform
from dynid.identification.regressor import joint_torque_regressor
from dynid.logs import Log, LogOptions, write_log
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

GAINS = np.array([10.0, 10.7, 8.5, 9.0, 9.5, 10.1])  # [N·m/A]
MASS = 2.5  # [kg]
COM = np.array([0.03, -0.02, 0.06])  # in tool0's frame [m]
RPY = (0.2, -0.1, 0.3)
INERTIA = {"ixx": 0.012, "ixy": 0.001, "ixz": -0.0005, "iyy": 0.009, "iyz": 0.0007, "izz": 0.006}
DAMPING = np.array([2.0, 2.5, 1.5, 0.2, 0.15, 0.05])  # [N·m·s/rad]
COULOMB = np.array([4.0, 5.0, 3.0, 0.4, 0.3, 0.1])  # [N·m]
OFFSET = np.array([0.05, -0.1, 0.08, 0.02, -0.03, 0.01])  # current sensor offsets [A]
CURRENT_NOISE = 0.02  # [A]
ENCODER_NOISE = 2e-5  # [rad]
DURATION = 15.0  # [s]


def with_payload(urdf, out, parent="tool0"):
    """A copy of ``urdf`` with a payload link fixed to ``parent`` (lxml, other elements kept)."""
    tree = etree.parse(str(urdf))
    robot = tree.getroot()
    link = etree.SubElement(robot, "link", name="payload")
    inertial = etree.SubElement(link, "inertial")
    etree.SubElement(inertial, "origin", xyz=" ".join(map(str, COM)), rpy=" ".join(map(str, RPY)))
    etree.SubElement(inertial, "mass", value=str(MASS))
    etree.SubElement(inertial, "inertia", **{k: str(v) for k, v in INERTIA.items()})
    joint = etree.SubElement(robot, "joint", name="payload_fixed", type="fixed")
    etree.SubElement(joint, "parent", link=parent)
    etree.SubElement(joint, "child", link="payload")
    etree.SubElement(joint, "origin", xyz="0 0 0", rpy="0 0 0")
    tree.write(str(out))
    return out


def payload_parameters():
    """The payload's standard parameters about tool0's frame (what the URDF copy describes)."""
    r = pin.rpy.rpyToMatrix(*RPY)
    i = INERTIA
    ic = np.array(
        [
            [i["ixx"], i["ixy"], i["ixz"]],
            [i["ixy"], i["iyy"], i["iyz"]],
            [i["ixz"], i["iyz"], i["izz"]],
        ]
    )
    return pin.Inertia(MASS, COM, r @ ic @ r.T).toDynamicParameters()


def with_friction(robot):
    robot.model.damping = DAMPING.copy()
    robot.model.friction = COULOMB.copy()
    return robot


def current_log(truth, setpoint, seed, source):
    """A simulated log of currents: τ/K + offset + noise, positions with encoder noise."""
    log = simulate(truth, setpoint, DURATION, measurement=Measurement.exact(), seed=seed)
    rng = np.random.default_rng(seed)
    q = log.q + rng.normal(0.0, ENCODER_NOISE, log.q.shape)
    current = log.tau / GAINS + OFFSET + rng.normal(0.0, CURRENT_NOISE, log.q.shape)
    return Log(t=log.t, joint_names=log.joint_names, q=q, current=current, source=source)


@pytest.fixture(scope="module")
def ur5():
    return load_robot("ur5")


@pytest.fixture(scope="module")
def loaded_urdf(ur5, tmp_path_factory):
    return with_payload(ur5.model_path, tmp_path_factory.mktemp("payload") / "ur5_payload.urdf")


@pytest.fixture(scope="module")
def logs(ur5, loaded_urdf):
    unloaded = with_friction(load_robot("ur5"))
    loaded = with_friction(load_robot(loaded_urdf))
    # Both runs follow set-points designed for the unloaded arm (its effort limits), like the
    # authors' repeated trajectory; the loaded run has another one.
    first = default_setpoint(unloaded, "fourier", DURATION, seed=1)
    second = default_setpoint(unloaded, "fourier", DURATION, seed=2)
    return (
        current_log(unloaded, first, 1, "unloaded.csv"),
        current_log(loaded, second, 2, "loaded.csv"),
    )


def test_payload_transform_is_pinocchios_merge_of_a_fixed_link(ur5, loaded_urdf):
    # The URDF copy, read by Pinocchio, holds the payload merged into the wrist_3 body: its
    # torques differ from the arm's by the wrist_3 regressor columns times A·π_payload.
    loaded = load_robot(loaded_urdf)
    frame = ur5.model.frames[ur5.model.getFrameId("tool0", pin.FrameType.BODY)]
    a = payload_transform(frame.placement)
    merged = loaded.model.inertias[6].toDynamicParameters()
    own = ur5.model.inertias[6].toDynamicParameters()
    np.testing.assert_allclose(a @ payload_parameters(), merged - own, atol=1e-12)
    rng = np.random.default_rng(0)
    q, dq, ddq = rng.normal(size=(3, 20, 6))
    y = joint_torque_regressor(ur5.model, ur5.model.createData(), q, dq, ddq)
    data_u, data_l = ur5.model.createData(), loaded.model.createData()
    diff = [
        pin.rnea(loaded.model, data_l, *x) - pin.rnea(ur5.model, data_u, *x)
        for x in zip(q, dq, ddq, strict=True)
    ]
    np.testing.assert_allclose(y[..., 50:60] @ a @ payload_parameters(), diff, atol=1e-10)


@pytest.mark.slow
def test_gains_within_one_percent_with_an_unknown_payload_com(ur5, logs):
    gains = identify_drive_gains(ur5, [logs[0]], [logs[1]], payload_mass=MASS, payload_link="tool0")
    assert isinstance(gains, DriveGains)
    assert gains.names == ur5.joint_names
    np.testing.assert_allclose(gains.gains, GAINS, rtol=0.01)
    # The standard deviations describe the errors: within 4σ, and all below 2 %.
    assert np.all(np.abs(gains.gains - GAINS) < 4 * gains.std)
    assert gains.status == ("ok",) * 6
    # The residual is the current noise left after the filter (white noise of 0.02 A, narrowed).
    assert np.all(gains.residuals < CURRENT_NOISE)
    # A point mass at the wrist-3 origin exerts no torque about wrist 2 and 3 that the unknown
    # COM cannot mimic: their gains come from the parameters shared with the other joints.
    assert np.isnan(gains.per_joint[4:]).all()
    np.testing.assert_allclose(gains.per_joint[:4], GAINS[:4], rtol=0.01)
    assert any(
        "wrist_3_joint: the payload does not determine this gain on its own" in n
        for n in gains.notes
    )
    # The payload's first moment is estimated with the gains (in the wrist_3 frame here, since
    # tool0 is rotated: the 3 combinations it determines).
    assert {"payload.mx", "payload.my", "payload.mz"} <= set(gains.payload)


@pytest.mark.slow
def test_known_com_and_per_joint_solve(ur5, logs):
    known = identify_drive_gains(
        ur5, logs[0], logs[1], payload_mass=MASS, payload_link="tool0", payload_com=COM
    )
    np.testing.assert_allclose(known.gains, GAINS, rtol=0.01)
    # Per joint, the known COM off the wrists' axes determines their gains too.
    np.testing.assert_allclose(known.per_joint, GAINS, rtol=0.01)
    alone = identify_drive_gains(
        ur5, logs[0], logs[1], payload_mass=MASS, payload_link="tool0", solve="per_joint"
    )
    np.testing.assert_allclose(alone.gains[:4], GAINS[:4], rtol=0.01)
    # Honest about the wrists: not determined by the payload alone, reported as NaN.
    assert alone.status[4:] == ("undetermined", "undetermined")
    assert np.isnan(alone.gains[4:]).all() and np.isinf(alone.std[4:]).all()
    assert "wrist_2_joint" not in alone.determined
    assert any("wrist_2_joint: drive gain not determined" in n for n in alone.notes)
    text = "\n".join(alone.lines())
    assert "undetermined" in text and "shoulder_lift_joint" in text


def test_torques_in_unknown_units_give_correction_factors(ur5, logs):
    # A log whose "torques" are the currents (amps written as N·m): the gains are the factors.
    as_torque = [replace_signal(log) for log in logs]
    gains = identify_drive_gains(
        ur5, as_torque[0], as_torque[1], payload_mass=MASS, payload_link="tool0"
    )
    assert gains.signal == "torque"
    np.testing.assert_allclose(gains.gains, GAINS, rtol=0.01)
    mixed = [logs[0], replace(as_torque[0], source="torque.csv")]
    with pytest.raises(LogFormatError, match=r"torque\.csv: no motor currents .* while other"):
        identify_drive_gains(ur5, mixed, logs[1], payload_mass=1.0, payload_link="tool0")


def replace_signal(log):
    return Log(t=log.t, joint_names=log.joint_names, q=log.q, tau=log.current, source=log.source)


def test_bad_payload_inputs(ur5, logs, tmp_path):
    kwargs = {"payload_link": "tool0"}
    with pytest.raises(InputError, match="payload mass must be a finite number of kg above 0"):
        identify_drive_gains(ur5, logs[0], logs[1], payload_mass=-1.0, **kwargs)
    with pytest.raises(ModelError, match="payload link 'gripper' is not a link of the robot"):
        identify_drive_gains(ur5, logs[0], logs[1], payload_mass=1.0, payload_link="gripper")
    with pytest.raises(InputError, match="centre of mass must be 3 finite numbers"):
        identify_drive_gains(ur5, logs[0], logs[1], payload_mass=1.0, payload_com=[0, 1], **kwargs)
    with pytest.raises(InputError, match="no loaded logs given"):
        identify_drive_gains(ur5, logs[0], [], payload_mass=1.0, **kwargs)
    # A loaded log with neither currents nor torques: the reader says which columns it needs.
    positions = tmp_path / "positions.csv"
    positions.write_text("t," + ",".join(f"q_{j}" for j in ur5.joint_names) + "\n0" + ",0" * 6)
    with pytest.raises(LogFormatError, match=r"positions\.csv: no torque columns .* i_<joint>"):
        identify_drive_gains(ur5, logs[0], positions, payload_mass=1.0, **kwargs)


@pytest.mark.slow
def test_dynid_gains_prints_and_writes_the_report(ur5, logs, tmp_path, capsys):
    # The default terms of the CLI are the library's.
    assert CLI_TERMS == DEFAULT_TERMS
    paths = [write_log(log, tmp_path / log.source) for log in logs]
    report = tmp_path / "gains.json"
    argv = ["gains", "--urdf", "ur5", "--unloaded", str(paths[0]), "--loaded", str(paths[1])]
    argv += ["--payload-mass", str(MASS), "--link", "tool0", "--report", str(report)]
    assert dynid(argv) == 0
    out = capsys.readouterr().out
    assert "drive gains with a 2.5 kg payload on tool0" in out and "shoulder_lift_joint" in out
    data = json.loads(report.read_text())
    got = np.array([j["gain"] for j in data["joints"]])
    np.testing.assert_allclose(got, GAINS, rtol=0.01)
    assert data["payload"]["mass"] == MASS and data["signal"] == "current"
    # The report must not overwrite an input.
    assert dynid([*argv[:-1], str(paths[0])]) == 2
    assert "dynid gains: error:" in capsys.readouterr().err


def test_identify_with_drive_gains_equals_identify_with_torques(tmp_path, capsys):
    # identify_robot(drive_gains=...) on a log of currents identifies what the torque log does.
    arm = load_robot("arm4")
    log = simulate(arm, default_setpoint(arm, "fourier", 6.0, seed=0), 6.0, seed=0)
    gains = dict(zip(arm.joint_names, [2.0, 3.0, 4.0, 5.0], strict=True))
    cur = Log(
        t=log.t,
        joint_names=log.joint_names,
        q=log.q,
        current=log.tau / list(gains.values()),
        source="current.csv",
    )
    options = {"filter": "harris:40:4", "terms": "none", "method": "ols", "force": True}
    torque = identify_robot("arm4", [log], **options)
    current = identify_robot("arm4", [cur], inputs=LogOptions(drive_gains=gains), **options)
    np.testing.assert_allclose(current.result.theta, torque.result.theta, rtol=1e-9)
    # The command line: --drive-gain JOINT=K, and a one-line error without it.
    current_csv = write_log(cur, tmp_path / "current.csv")
    argv = ["identify", str(current_csv), "--urdf", "arm4", "--out", str(tmp_path / "x.urdf")]
    argv += ["--filter", "harris:40:4", "--friction", "none", "--force"]
    spec = ",".join(f"{j}={k}" for j, k in gains.items())
    assert dynid([*argv, "--drive-gain", spec]) == 0, capsys.readouterr().err
    assert (tmp_path / "x.urdf").exists()
    (tmp_path / "x.urdf").unlink()
    capsys.readouterr()
    assert dynid(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--drive-gain JOINT=K" in err
    assert not (tmp_path / "x.urdf").exists()


# --- the UR10e dataset (Mamedov et al.), when present -----------------------------------------

ROOT = Path(__file__).resolve().parents[1]
CHECKOUT = Path(os.environ.get("DYNID_UR10E_DATA", "/work/data/dynamic_calibration"))
#: The authors' gains (UR10E_parameters.txt), estimated by their code from the 14harm50sec pair.
AUTHORS = np.array([10.0, 10.6956, 8.4566, 9.0029, 9.48, 10.1232])
PAIRS = {
    "14harm50sec": ("ur-20_02_19_14harm50sec", "ur-20_02_19_14harm50secLoad"),
    "01_31": ("ur-20_01_31-unload", "ur-20_01_31-load"),
}

needs_data = pytest.mark.skipif(
    not (CHECKOUT / "dataset_ur10e").is_dir(),
    reason="UR10e dataset not available: set DYNID_UR10E_DATA to a checkout of "
    "github.com/shamilmamedov/dynamic_calibration",
)


@pytest.mark.slow
@needs_data
def test_ur10e_gains_from_two_payload_runs(tmp_path):
    example = runpy.run_path(str(ROOT / "examples" / "ur10e_dataset.py"))
    runs = [r for pair in PAIRS.values() for r in pair]
    example["convert"](CHECKOUT, tmp_path, only=runs, strip_meshes=True)
    robot = load_robot(tmp_path / "ur10e.urdf")
    found = {}
    for name, (unloaded, loaded) in PAIRS.items():
        found[name] = identify_drive_gains(
            robot,
            tmp_path / f"{unloaded}.csv",
            tmp_path / f"{loaded}.csv",
            payload_mass=2.805,  # estimate_drive_gains.m
            payload_link="ee_link",  # the frame of their load regressor (the URDF's 7th joint)
        )
    a, b = found["14harm50sec"], found["01_31"]
    # Shoulder lift, elbow, wrist 1: two independent pairs of runs agree within 3 %.
    np.testing.assert_allclose(a.gains[1:4], b.gains[1:4], rtol=0.03)
    # They are 13-19 % above the authors' gains: the authors' equation-error least squares
    # (current × K among the regressors) shrinks K under current noise and model error; on the
    # same samples it gives their values, and its K1 collapses to ~1.6 N·m/A, which is why their
    # code bounds K1 > 10. A sanity check of magnitude only: neither is a measurement.
    ratio = a.gains / AUTHORS
    assert np.all((ratio[1:4] > 1.05) & (ratio[1:4] < 1.25)), ratio
    assert np.all(np.abs(a.gains / AUTHORS - 1) < 0.25), ratio
    # Honest standard deviations: joint 1 (friction-dominated) is flagged.
    assert a.status[0] == "poor"
