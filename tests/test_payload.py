"""Payload identification (issue "Real drives ... Payload identification"): ``dynid.payload``.

The issue's goal, on a simulated UR5 (example-robot-data) carrying a 2.5 kg load on ``tool0``
(centre of mass (10, −20, 40) mm in tool0's frame, inertia about it diag(4, 5, 3)·10⁻³ kg·m²),
the robot's model being the one ``identify_robot`` identified from a log *without* the load
(starting from a URDF with every body perturbed, as in the acceptance tests): mass within 0.3 %,
centre of mass within 1 mm, and the written URDF's held-out torque error ≤ 0.1 % (Pinocchio's
RNEA along a held-out loaded log's true motion against its noise-free torques), where the
identified robot without the payload is 26 % off. Logs: 20 s Fourier excitations, 18-bit
position encoders, torque noise σ = 0.05 N·m. Measured on this machine (``pytest -s`` prints):
mass 0.004 % off, COM within 0.05 mm, held-out 0.004 % (26 % without); with joint friction
0.006 %, 0.09 mm, 0.014 %.

``pytest tests/test_payload.py -s`` prints the figures.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynid import identify_robot, load_robot
from dynid.cli import main
from dynid.dynamics.rigid import inverse_dynamics
from dynid.exceptions import InputError, JointMismatchError
from dynid.logs import Log, write_log
from dynid.model.parametrization import perturb_bodies
from dynid.model.urdf_writer import body_parameters, write_identified_urdf
from dynid.payload import (
    identify_payload,
    known_robot,
    payload_frame,
    render_payload_urdf,
    rigid_body,
    standard_parameters,
    write_payload_urdf,
)
from dynid.payload.urdf import check_payload_link
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import RK4, default_setpoint, simulate

MASS = 2.5  # [kg]
COM = np.array([0.01, -0.02, 0.04])  # [m] in tool0's frame
INERTIA = np.diag([0.004, 0.005, 0.003])  # [kg·m²] about the COM, tool0's axes
LINK = "tool0"
MEASUREMENT = Measurement(bits=18, noise=0.0, position_noise=0.0, torque_noise=0.05)
DURATION = 20.0
# Joint friction of the friction case: viscous [N·m·s/rad], Coulomb [N·m]. The wrist's Coulomb
# levels stay within what RK4 integrates at 0.5 ms (f_c < 2.8 ε M_jj / Δ, dynid.dynamics.rigid).
VISCOUS = np.array([1.0, 1.0, 0.8, 0.3, 0.3, 0.05])
COULOMB = np.array([2.0, 2.0, 1.5, 0.6, 0.6, 0.2])
# A torque-sensor bias [N·m] (a term no URDF holds: only the robot report keeps it).
OFFSET = np.array([0.5, -0.8, 0.3, 0.1, -0.1, 0.05])
# The identification's own filter for the CLI tests (the automatic choice is tested above).
FILTER = "harris:55:6"


def ur5(payload: bool, friction: bool = False):
    """The true UR5, with the payload on tool0 and joint friction if asked."""
    robot = load_robot("ur5")
    model = robot.model
    if friction:
        model.damping = VISCOUS.copy()
        model.friction = COULOMB.copy()
    if payload:
        frame = model.frames[model.getFrameId(LINK)]
        joint = frame.parentJoint
        model.inertias[joint] = model.inertias[joint] + frame.placement.act(
            pin.Inertia(MASS, COM, INERTIA)
        )
    return robot


def relative_rms(urdf, log: Log, offset: np.ndarray | None = None) -> float:
    """A URDF's torque error along a log's true motion against its noise-free torques."""
    robot = load_robot(urdf)
    model = robot.model
    tau = inverse_dynamics(model, model.createData(), log.q_true, log.dq, log.ddq)
    if offset is not None:
        tau = tau + offset
    return float(np.sqrt(np.sum((tau - log.tau_true) ** 2) / np.sum(log.tau_true**2)))


class Case:
    """Logs of the UR5 without and with the payload, and the robot identified without it."""

    def __init__(self, directory: Path, friction: bool) -> None:
        self.dir = directory
        self.friction = friction
        substeps = 2 if friction else 1
        self.logs: dict[str, Log] = {}
        for tag, payload, seed in (("free", False, 1), ("load", True, 3), ("held", True, 4)):
            truth = ur5(payload, friction)
            sp = default_setpoint(truth, "fourier", DURATION, seed=seed)
            log = simulate(
                truth,
                sp,
                DURATION,
                measurement=MEASUREMENT,
                seed=seed,
                integrator=RK4(substeps=substeps),
            )
            self.logs[tag] = log
            write_log(log, directory / f"{tag}.npz")
        truth = ur5(False)
        self.perturbed = directory / "perturbed.urdf"
        write_identified_urdf(
            truth.model_path, self.perturbed, truth, perturb_bodies(truth.model, seed=5)
        )
        self.robot = directory / "robot.urdf"
        identify_robot(
            self.perturbed,
            [directory / "free.npz"],
            out=self.robot,
            report=directory / "robot.json",
            terms="viscous+coulomb" if friction else "none",
        )

    def path(self, tag: str) -> Path:
        return self.dir / f"{tag}.npz"


@pytest.fixture(scope="module")
def plain(tmp_path_factory):
    return Case(tmp_path_factory.mktemp("ur5_payload"), friction=False)


@pytest.fixture(scope="module")
def rough(tmp_path_factory):
    return Case(tmp_path_factory.mktemp("ur5_payload_friction"), friction=True)


def check_goal(result, out: Path, robot: Path, held: Log, label: str, offset=None) -> None:
    """The issue's goal: mass, COM, the written URDF's held-out torque error."""
    with_payload = relative_rms(out, held, offset)
    without = relative_rms(robot, held, offset)
    mass_error = abs(result.mass - MASS) / MASS
    com_error = float(np.max(np.abs(result.com - COM)))
    print(
        f"\n{label}: filter {result.filter}, {result.seconds:.2f} s"
        f"\n  mass {result.mass:.5f} kg ({100 * mass_error:.3g} % off, std "
        f"{result.mass_std:.2g}), COM error {1e3 * com_error:.3g} mm (std "
        f"{np.array2string(1e3 * result.com_std, precision=2)} mm)"
        f"\n  held-out torque error of the written URDF {100 * with_payload:.3g} %, the robot "
        f"without the payload {100 * without:.3g} %"
        f"\n  principal moments {np.array2string(result.principal_moments, precision=4)} kg·m² "
        f"(true {np.sort(np.diag(INERTIA))})"
    )
    assert mass_error <= 0.003
    assert com_error <= 1e-3
    assert with_payload <= 0.001
    assert without > 0.2  # the payload matters (measured: 26 %)
    moments = result.principal_moments
    assert moments[0] >= 0 and moments[0] + moments[1] >= moments[2]
    assert result.validation is not None
    assert result.validation.relative_rms < 0.1 * result.validation.prior_relative_rms


@pytest.mark.slow
def test_ur5_payload_meets_the_issue_goal(plain, tmp_path):
    result = identify_payload(
        plain.robot, [plain.path("load")], LINK, validate=[plain.path("held")]
    )
    out = tmp_path / "with_payload.urdf"
    write_payload_urdf(plain.robot, out, LINK, result)
    check_goal(result, out, plain.robot, plain.logs["held"], "UR5 + 2.5 kg on tool0")
    assert result.joint == "wrist_3_joint" and result.link == LINK
    assert result.filter_selection is not None  # chosen automatically
    assert result.known.terms.width == 0  # a model without joint friction


@pytest.mark.slow
def test_joint_friction_is_kept_from_the_robots_identification(rough, tmp_path):
    robot = load_robot(rough.robot)
    # The robot identification found the friction (it is in the URDF's <dynamics>).
    np.testing.assert_allclose(robot.model.damping, VISCOUS, rtol=0.05, atol=0.01)
    np.testing.assert_allclose(robot.model.friction, COULOMB, rtol=0.05, atol=0.02)
    result = identify_payload(
        rough.robot, [rough.path("load")], LINK, validate=[rough.path("held")]
    )
    out = tmp_path / "with_payload.urdf"
    write_payload_urdf(rough.robot, out, LINK, result)
    label = "UR5 with joint friction + 2.5 kg on tool0"
    check_goal(result, out, rough.robot, rough.logs["held"], label)
    kept = result.known.describe()
    assert set(kept) == {f"{j}.{s}" for j in robot.joint_names for s in ("fv", "fc")}
    assert all(v["from"] == "model" for v in kept.values())
    # The written URDF keeps the friction as it was.
    with_payload = load_robot(out).model
    np.testing.assert_array_equal(with_payload.damping, robot.model.damping)
    np.testing.assert_array_equal(with_payload.friction, robot.model.friction)


@pytest.mark.slow
def test_the_identified_model_file_carries_the_terms_a_urdf_cannot_hold(rough, tmp_path):
    """Torque offsets identified from the robot's logs: in the model file's extension and the
    JSON report, so the payload is identified against the whole robot either way."""
    logs = {}
    for tag in ("free", "load", "held"):
        log = rough.logs[tag]
        logs[tag] = replace(log, tau=log.tau + OFFSET, tau_true=log.tau_true + OFFSET)
        write_log(logs[tag], tmp_path / f"{tag}.npz")
    robot, report = tmp_path / "robot.urdf", tmp_path / "robot.json"
    # Joint terms chosen from the data (the default): the offsets are found.
    identify_robot(rough.perturbed, [tmp_path / "free.npz"], out=robot, report=report)
    joints = load_robot(robot).joint_names
    load = [tmp_path / "load.npz"]
    result = identify_payload(
        robot, load, LINK, validate=[tmp_path / "held.npz"], robot_report=report, filter=FILTER
    )
    kept = result.known.describe()
    assert all(kept[f"{j}.offset"]["from"] == "report" for j in joints)
    offsets = np.array([kept[f"{j}.offset"]["value"] for j in joints])
    np.testing.assert_allclose(offsets, OFFSET, atol=0.05)
    out = tmp_path / "with_payload.urdf"
    write_payload_urdf(robot, out, LINK, result)
    label = "UR5, friction and torque offsets, with --robot-report"
    check_goal(result, out, robot, logs["held"], label, offset=offsets)
    # Without the report, the model file itself holds the offsets (dynid's extension).
    alone = identify_payload(robot, load, LINK, filter=FILTER)
    print(f"  the model file alone: mass {alone.mass:.4f} kg")
    kept = alone.known.describe()
    assert all(kept[f"{j}.offset"]["from"] == "model" for j in joints)
    assert abs(alone.mass - MASS) / MASS < 0.003
    # Read as a plain URDF (no extension), the model has no offsets at all.
    plain = identify_payload(load_robot(robot, extensions=False), load, LINK, filter=FILTER)
    assert not any(k.endswith(".offset") for k in plain.known.describe())


# --------------------------------------------------------------------------------------------
# The command line.


def hashes(directory: Path) -> dict[str, str]:
    return {
        p.name: hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.iterdir())
        if p.is_file()
    }


def inserted_once(original: str, new: str) -> str:
    """The text ``new`` adds to ``original``, checking that it adds one block and nothing else."""
    prefix = 0
    while prefix < len(original) and original[prefix] == new[prefix]:
        prefix += 1
    suffix = len(original) - prefix
    assert new.endswith(original[prefix:])
    assert len(new) - suffix >= prefix
    return new[prefix : len(new) - suffix]


def test_command_writes_the_urdf_and_the_json_report(plain, tmp_path, capsys):
    out, report = tmp_path / "with.urdf", tmp_path / "payload.json"
    argv = ["payload", "--urdf", str(plain.robot), str(plain.path("load")), "--link", LINK]
    argv += ["--out", str(out), "--report", str(report), "--validate", str(plain.path("held"))]
    assert main([*argv, "--filter", FILTER]) == 0
    printed = capsys.readouterr().out
    assert "mass" in printed and "without" in printed and str(out) in printed
    data = json.loads(report.read_text())
    assert set(data["payload"]) == {"link", "mass", "com", "inertia"}
    payload = data["payload"]
    assert payload["link"] == LINK
    assert abs(payload["mass"] - MASS) <= 0.003 * MASS
    assert np.max(np.abs(np.array(payload["com"]) - COM)) <= 1e-3
    inertia = np.array(payload["inertia"])
    assert inertia.shape == (3, 3) and np.allclose(inertia, inertia.T)
    assert data["validation"]["with_payload"] < 0.01 < 0.2 < data["validation"]["without_payload"]
    # The copy is the input plus one block: the payload's link and its fixed joint.
    block = inserted_once(plain.robot.read_text(), out.read_text())
    assert '<link name="payload">' in block and '<parent link="tool0"/>' in block
    assert relative_rms(out, plain.logs["held"]) <= 0.001


def still_but_one_joint(joint: int) -> Log:
    """The loaded UR5 moving one joint only (0.2 Hz, ±0.5 rad), exact torques plus noise."""
    truth = ur5(payload=True)
    model = truth.model
    t = np.arange(0.0, 10.0, 1e-3)
    q = np.tile([0.3, -1.2, 1.5, -0.5, 1.2, 0.4], (t.size, 1))
    dq, ddq = np.zeros_like(q), np.zeros_like(q)
    w = 2 * np.pi * 0.2
    q[:, joint] += 0.5 * np.sin(w * t)
    dq[:, joint] = 0.5 * w * np.cos(w * t)
    ddq[:, joint] = -0.5 * w * w * np.sin(w * t)
    tau = inverse_dynamics(model, model.createData(), q, dq, ddq)
    noise = 0.05 * np.random.default_rng(0).standard_normal(tau.shape)
    return Log(t, truth.joint_names, q, tau + noise, source="pan_only.csv")


#: Bad input → (logs, options replacing or adding to the good run's, what the error says).
BAD = {
    "unknown link": ("{load}", ["--link", "gripper"], "no link 'gripper' (links: base_link"),
    "link fixed to the world": ("{load}", ["--link", "base_link"], "fixed to the world"),
    "output over a log": ("{load}", ["--out", "{load}"], "would overwrite the input"),
    "output over the URDF": ("{load}", ["--out", "{urdf}"], "would overwrite the input"),
    "report over the output": ("{load}", ["--report", "{dir}/with.urdf"], "would overwrite"),
    "missing log": ("{dir}/missing.csv", [], "missing.csv: no such log file"),
    "missing directory": ("{load}", ["--out", "{dir}/nowhere/with.urdf"], "does not exist"),
    "robot report not JSON": ("{load}", ["--robot-report", "{load}"], "not a JSON report"),
    "payload name taken": ("{load}", ["--name", "wrist_3_link"], "already has a link"),
    "poorly excited": ("{dir}/pan_only.csv", [], "do not move the payload on tool0 enough"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_command_refuses_bad_input_with_one_line_and_writes_nothing(case, plain, tmp_path, capsys):
    urdf = tmp_path / "robot.urdf"
    urdf.write_bytes(plain.robot.read_bytes())
    load = tmp_path / "load.npz"
    load.write_bytes(plain.path("load").read_bytes())
    write_log(still_but_one_joint(0), tmp_path / "pan_only.csv")
    before = hashes(tmp_path)
    log, options, expected = BAD[case]
    fill = {"load": str(load), "urdf": str(urdf), "dir": str(tmp_path)}
    argv = ["payload", "--urdf", str(urdf), log.format(**fill), "--link", LINK]
    argv += ["--out", str(tmp_path / "with.urdf"), "--filter", FILTER]
    for flag, value in zip(options[::2], options[1::2], strict=True):
        value = value.format(**fill)
        if flag in argv:
            argv[argv.index(flag) + 1] = value
        else:
            argv += [flag, value]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("dynid payload: error: ")
    assert expected in err and "Traceback" not in err
    assert hashes(tmp_path) == before  # nothing written, inputs untouched


# --------------------------------------------------------------------------------------------
# The pieces: the URDF writer, the frame transforms, the known robot.


class Body:
    """A payload given directly (what write_payload_urdf needs of a PayloadResult)."""

    def __init__(self, mass, com, inertia) -> None:
        self.mass, self.com, self.inertia = mass, np.asarray(com), np.asarray(inertia)


def test_written_urdf_is_the_input_plus_the_payload_as_pinocchio_merges_it(tmp_path):
    robot = load_robot("ur5")
    out = tmp_path / "with.urdf"
    body = Body(MASS, COM, INERTIA + np.array([[0, 1e-4, 0], [1e-4, 0, 0], [0, 0, 0]]))
    write_payload_urdf(robot.model_path, out, LINK, body)
    before, after = robot.model, load_robot(out).model
    frame = before.frames[before.getFrameId(LINK)]
    expected = body_parameters(before)
    placed = frame.placement.act(pin.Inertia(body.mass, body.com, body.inertia))
    expected[frame.parentJoint - 1] += placed.toDynamicParameters()
    np.testing.assert_allclose(body_parameters(after), expected, rtol=1e-12, atol=1e-15)
    assert after.frames[after.getFrameId("payload")].parentJoint == frame.parentJoint
    inserted_once(Path(robot.model_path).read_text(), out.read_text())


def test_written_urdf_keeps_crlf_line_endings_and_refuses_what_is_no_rigid_body(tmp_path):
    urdf = tmp_path / "crlf.urdf"
    urdf.write_bytes(Path(load_robot("ur5").model_path).read_text().replace("\n", "\r\n").encode())
    text = render_payload_urdf(urdf, LINK, Body(MASS, COM, INERTIA))
    assert text.count("\n") == text.count("\r\n")
    with pytest.raises(InputError, match="triangle"):
        render_payload_urdf(urdf, LINK, Body(MASS, COM, np.diag([1e-3, 1e-3, 3e-3])))
    with pytest.raises(InputError, match="mass"):
        render_payload_urdf(urdf, LINK, Body(0.0, COM, INERTIA))
    with pytest.raises(InputError, match="already has a joint 'ee_fixed_joint'"):
        render_payload_urdf(urdf, LINK, Body(MASS, COM, INERTIA), name="ee_fixed")
    with pytest.raises(InputError, match="overwrite"):
        write_payload_urdf(urdf, urdf, LINK, Body(MASS, COM, INERTIA))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["crlf.urdf"]


def test_link_frame_parameters_round_trip_and_their_jacobian():
    robot = load_robot("ur5")
    frame = payload_frame(robot, LINK)
    assert not np.allclose(frame.rotation, np.eye(3))  # tool0 is turned: a real test
    inertia = INERTIA + np.array([[0, 2e-4, -1e-4], [2e-4, 0, 3e-4], [-1e-4, 3e-4, 0]])
    pi = standard_parameters(frame, MASS, COM, inertia)
    mass, com, back, jac = rigid_body(frame, pi)
    assert mass == pytest.approx(MASS, rel=1e-14)
    np.testing.assert_allclose(com, COM, atol=1e-15)
    np.testing.assert_allclose(back, inertia, atol=1e-15)
    # The Jacobian of [COM, inertia] against central differences.
    h = 1e-7 * np.maximum(np.abs(pi), 1e-3)
    numeric = np.empty((12, 10))
    for k in range(10):
        step = np.zeros(10)
        step[k] = h[k]
        plus, minus = rigid_body(frame, pi + step), rigid_body(frame, pi - step)
        numeric[:, k] = (np.r_[plus[1], plus[2].ravel()] - np.r_[minus[1], minus[2].ravel()]) / (
            2 * h[k]
        )
    np.testing.assert_allclose(jac, numeric, rtol=1e-6, atol=1e-9)


def test_unknown_and_unmoved_links_are_named():
    robot = load_robot("ur5")
    with pytest.raises(InputError, match=r"no link 'gripper' \(links the robot moves: "):
        payload_frame(robot, "gripper")
    with pytest.raises(InputError, match="fixed to the world"):
        payload_frame(robot, "world")


def test_known_robot_torque_is_the_inverse_dynamics_with_the_models_joint_terms():
    robot = load_robot("ur5")
    model = robot.model
    rng = np.random.default_rng(1)
    model.armature = rng.uniform(0.0, 0.5, 6)
    model.damping = VISCOUS.copy()
    model.friction = COULOMB.copy()
    known = known_robot(robot)
    assert {t for ts in known.terms.terms for t in ts} == {"armature", "viscous", "coulomb"}
    q, dq, ddq = (rng.uniform(-2, 2, (50, 6)) for _ in range(3))
    from dynid.identification.regressor import joint_torque_regressor

    y = joint_torque_regressor(model, model.createData(), q, dq, ddq)
    got = y @ known.rigid + known.joint_torque(dq, ddq)
    want = inverse_dynamics(model, model.createData(), q, dq, ddq)
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-10)


def test_robot_report_terms_override_the_models_and_bad_reports_are_named(tmp_path):
    robot = load_robot("ur5")
    robot.model.damping = VISCOUS.copy()
    joints = list(robot.joint_names)
    report = {
        "robot": {"joints": joints},
        "parameters": [
            {"name": "elbow_joint.fv", "value": 9.0},
            {"name": "wrist_1_joint.offset", "value": -0.3},
            {"name": "wrist_3_link.m", "value": 0.1879},  # the model's own: no warning
        ],
    }
    known = known_robot(robot, report)
    described = known.describe()
    assert described["elbow_joint.fv"] == {"value": 9.0, "unit": "N·m·s/rad", "from": "report"}
    assert described["wrist_1_joint.offset"]["from"] == "report"
    assert described["shoulder_pan_joint.fv"] == {
        "value": VISCOUS[0], "unit": "N·m·s/rad", "from": "model"
    }  # fmt: skip
    assert known.warnings == ()
    other = {**report, "parameters": [{"name": "wrist_3_link.m", "value": 0.5}]}
    assert "not the model's" in known_robot(robot, other).warnings[0]
    with pytest.raises(JointMismatchError, match="joints"):
        known_robot(robot, {"robot": {"joints": ["a", "b"]}, "parameters": []})
    bad = tmp_path / "r.json"
    bad.write_text("{not json")
    with pytest.raises(InputError, match=r"r\.json: not a JSON report"):
        known_robot(robot, bad)
    bad.write_text('{"payload": {}}')
    with pytest.raises(InputError, match="not a dynid identify report"):
        known_robot(robot, bad)


def test_load_dependent_friction_is_loaded_by_the_payload_too(sines):
    """Friction growing with the joint's load: the load includes the payload (one refit)."""
    from dynid.dynamics.terms import JointTerms

    truth, robot = ur5(payload=True), load_robot("ur5")
    model = truth.model
    t, q, dq, ddq = sines(6, duration=20.0, seed=3)
    rigid = inverse_dynamics(model, model.createData(), q, dq, ddq)
    mu = {"fc_load_motoring": 0.08, "fc_load_braking": 0.04}
    joints = robot.joint_names[:3]
    terms = JointTerms.per_joint(
        robot.joint_names, {j: ("load_motoring", "load_braking") for j in joints}
    ).with_load_reference(np.ones(1))
    values = np.array([mu[f"fc_load_{t.split('_')[1]}"] for _, t in terms.columns_of])
    tau = rigid + terms.columns(dq, ddq, rigid=rigid[:, :, None]) @ values
    log = Log(t, robot.joint_names, q, tau, dq=dq, ddq=ddq, q_true=q, tau_true=tau)
    report = {"parameters": [{"name": n, "value": float(v)} for n, v in zip(
        terms.names, values, strict=True)]}  # fmt: skip
    result = identify_payload(robot, [log], LINK, filter="harris:40:6", robot_report=report)
    print(f"\nload-dependent friction: mass {result.mass:.5f} kg, COM {1e3 * result.com} mm")
    assert abs(result.mass - MASS) <= 0.003 * MASS
    assert np.max(np.abs(result.com - COM)) <= 1e-3
    blind = identify_payload(robot, [log], LINK, filter="harris:40:6")
    assert abs(blind.mass - MASS) > 0.01 * MASS


def test_an_unexcited_inertia_is_a_warning_and_stays_physical(plain):
    """Only the last wrist turning: mass and COM are determined, the inertia only about its axis."""
    result = identify_payload(plain.robot, [still_but_one_joint(5)], LINK, filter=FILTER)
    assert any("inertia is poorly determined" in w for w in result.warnings)
    assert abs(result.mass - MASS) <= 0.003 * MASS
    assert np.max(np.abs(result.com - COM)) <= 1e-3
    moments = result.principal_moments
    # Held near a 5 cm sphere (0.0025 kg·m²) where not excited, not the noise's 1e9 kg·m².
    assert 0 <= moments[0] and moments[0] + moments[1] >= moments[2] and moments[2] < 0.01


def test_a_urdf_with_a_nameless_link_gets_the_list_of_links_not_a_type_error(tmp_path):
    urdf = tmp_path / "r.urdf"
    urdf.write_text(
        '<robot name="r"><link name="base"/><link/><joint name="j" type="fixed">'
        '<parent link="base"/><child link="base"/></joint></robot>'
    )
    with pytest.raises(InputError, match=r"no link 'tool0' \(links: base, and a <link> without"):
        check_payload_link(urdf, "tool0")
