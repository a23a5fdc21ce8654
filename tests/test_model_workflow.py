"""One identified model, from the fit to every file and every use (``dynid identify`` → files).

A simulated UR5 whose drives have viscous and Coulomb friction and a torque offset (a term no
URDF holds) is identified with its joint terms fixed; then:

- the model file holds the whole model: ``load_robot(OUT)`` gives back every term bitwise and the
  inertials of the report; a plain URDF reader gets the standard part (refitted without offsets);
- ``dynid predict`` on the held-out log gives the identification report's figures, for the
  identified model and for the input model;
- an independent implementation of the documented term table (written here from the table of
  :mod:`dynid.dynamics.terms`, Pinocchio's RNEA for the rigid bodies) predicts the same torques;
- ``dynid simulate --urdf OUT`` applies every term;
- bad input to ``dynid predict`` gets one line and exit code 2, with nothing written.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot, read_log, write_log
from dynid.cli import main as dynid
from dynid.dynamics.terms import COULOMB_EPS, DEFAULT_STRIBECK_VELOCITY, SUFFIX
from dynid.model.extension import NAMESPACE
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

FILTER = "harris:40:4"
TERMS = "viscous+coulomb+offset"
# One identification (a few seconds) shared by the module.
pytestmark = pytest.mark.slow
OFFSET = np.array([0.8, -1.2, 0.5, 0.3, -0.2, 0.1])  # [N·m]


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    root = tmp_path_factory.mktemp("model")
    truth = load_robot("ur5")
    truth.model.damping[:] = 0.8
    truth.model.friction[:] = 1.2
    for seed, tag in ((1, "train"), (2, "held")):
        sp = default_setpoint(truth, "fourier", 20.0, seed=seed)
        log = simulate(truth, sp, 20.0, measurement=Measurement(bits=18, noise=0.02), seed=seed)
        log = type(log)(**{**log.__dict__, "tau": log.tau + OFFSET})
        write_log(log, root / f"{tag}.csv")
    argv = ["identify", "--urdf", "ur5", str(root / "train.csv"), "--out", str(root / "id.urdf")]
    argv += ["--validate", str(root / "held.csv"), "--report", str(root / "r.json")]
    argv += ["--filter", FILTER, "--terms", TERMS]
    assert dynid(argv) == 0
    return root, json.loads((root / "r.json").read_text())


def _values(report, part="parameters"):
    rows = report[part] if part == "parameters" else report["standard_part"]["parameters"]
    return {p["name"]: p["value"] for p in rows}


def test_the_model_file_holds_every_identified_term_and_reads_back_exactly(case):
    root, report = case
    values = _values(report)
    model = load_robot(root / "id.urdf")
    terms = model.terms.value_of()
    for joint, own in terms.items():
        for term in ("viscous", "coulomb", "offset"):
            assert own[term] == values[f"{joint}.{SUFFIX[term]}"]  # bitwise
    assert terms["shoulder_pan_joint"]["offset"] == pytest.approx(OFFSET[0], abs=0.05)
    for j, body in enumerate(model.model.inertias[1:]):
        link = list(values)[10 * j].split(".")[0]
        got = np.asarray(body.toDynamicParameters())
        want = np.array([values[f"{link}.{p}"] for p in ("m", "mx", "my", "mz")])
        np.testing.assert_allclose(got[:4], want, rtol=1e-12, atol=1e-15)
    # What a standard URDF consumer reads: the standard part, refitted without the offsets.
    text = (root / "id.urdf").read_text()
    assert NAMESPACE in text and "<dynid:terms" in text
    plain = pin.buildModelFromUrdf(str(root / "id.urdf"))
    standard = _values(report, "standard")
    damping = [standard[f"{j}.fv"] for j in model.joint_names]
    np.testing.assert_allclose(np.asarray(plain.damping), damping, rtol=1e-12)
    assert not any(name.endswith(".offset") for name in standard)


def test_predict_gives_the_identification_reports_figures(case, tmp_path, capsys):
    root, report = case
    held = report["validation"][0]
    for model, key in ((root / "id.urdf", "relative_rms"), ("ur5", "prior_relative_rms")):
        out, rep = tmp_path / "p.csv", tmp_path / "p.json"
        argv = ["predict", "--model", str(model), str(root / "held.csv"), "--out", str(out)]
        argv += ["--report", str(rep), "--filter", FILTER]
        assert dynid(argv) == 0, capsys.readouterr().err
        fit = json.loads(rep.read_text())["fit"]
        assert fit["relative_rms"] == pytest.approx(held[key], rel=1e-9)
    # The identified model's file records its filter and sampling period: no --filter needed.
    assert dynid(["predict", "--model", str(root / "id.urdf"), str(root / "held.csv"), "--out",
                  str(out), "--report", str(rep)]) == 0  # fmt: skip
    fit = json.loads(rep.read_text())["fit"]
    assert fit["relative_rms"] == pytest.approx(held["relative_rms"], rel=1e-9)
    log = read_log(out)  # the prediction is a dynid log: t, q_, tau_ (predicted), residual_
    assert log.joint_names == tuple(load_robot("ur5").joint_names)
    assert "residual_elbow_joint" in out.read_text().splitlines()[0]


def _independent(urdf: Path, q, dq, ddq):
    """The full model from the documented table, with no dynid code: lxml, Pinocchio, numpy."""
    from lxml import etree

    root = etree.parse(str(urdf)).getroot()
    ns = {"dynid": NAMESPACE}
    model = pin.buildModelFromUrdf(str(urdf))
    for link in root.findall("link"):
        full = link.find("dynid:inertial", ns)
        if full is None:
            continue
        mass = float(full.find("mass").get("value"))
        xyz = np.array(full.find("origin").get("xyz").split(), float)
        i = full.find("inertia").attrib
        inertia = np.array(
            [
                [float(i["ixx"]), float(i["ixy"]), float(i["ixz"])],
                [float(i["ixy"]), float(i["iyy"]), float(i["iyz"])],
                [float(i["ixz"]), float(i["iyz"]), float(i["izz"])],
            ]
        )
        frame = model.frames[model.getFrameId(link.get("name"))]
        body = frame.placement.act(pin.Inertia(mass, xyz, inertia))
        model.inertias[frame.parentJoint] = body
    terms = {j.get("name"): j.find("dynid:terms", ns) for j in root.findall("joint")}
    model.damping[:] = 0.0
    model.friction[:] = 0.0
    model.armature[:] = 0.0
    data = model.createData()
    tau = np.array([pin.rnea(model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)])
    for k in range(1, model.njoints):
        element = terms[model.names[k]]
        value = {n: float(element.get(n, 0.0)) for n in ("fv", "fc", "offset", "armature")}
        v = model.joints[k].idx_v
        s = np.tanh(dq[:, v] / COULOMB_EPS)
        tau[:, v] += value["armature"] * ddq[:, v] + value["fv"] * dq[:, v] + value["fc"] * s
        tau[:, v] += value["offset"]
    assert DEFAULT_STRIBECK_VELOCITY > 0  # (no Stribeck term in this model)
    return tau


def test_an_independent_implementation_of_the_term_table_predicts_the_same(case):
    root, _ = case
    rng = np.random.default_rng(0)
    q, dq, ddq = (rng.uniform(-1, 1, (50, 6)) for _ in range(3))
    model = load_robot(root / "id.urdf")
    np.testing.assert_allclose(
        model.inverse_dynamics(q, dq, ddq), _independent(root / "id.urdf", q, dq, ddq), atol=1e-9
    )


def test_simulate_applies_every_identified_term(case, tmp_path):
    root, _ = case
    out = tmp_path / "sim.csv"
    argv = ["simulate", "--urdf", str(root / "id.urdf"), "--out", str(out), "--duration", "3"]
    assert dynid([*argv, "--excitation", "fourier", "--noise", "0"]) == 0
    log = read_log(out)
    model = load_robot(root / "id.urdf")
    tau = model.inverse_dynamics(log.q_true, log.dq, log.ddq)
    err = np.sqrt(np.mean((tau - log.tau_true) ** 2)) / np.sqrt(np.mean(log.tau_true**2))
    assert err < 1e-6


def _refused(capsys, argv, *outputs):
    assert dynid(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "Traceback" not in err[0]
    assert not any(Path(o).exists() for o in outputs)
    return err[0]


def test_predict_refuses_bad_input_with_one_line_and_writes_nothing(case, tmp_path, capsys):
    root, _ = case
    out = tmp_path / "p.csv"
    # A model whose joints are not the log's.
    line = _refused(capsys, ["predict", "--model", "arm4", str(root / "held.csv"), "--out",
                             str(out)], out)  # fmt: skip
    assert "joint" in line
    # A model file with an unknown extension attribute.
    bad = tmp_path / "bad.urdf"
    bad.write_text(
        (root / "id.urdf").read_text().replace("<dynid:terms ", '<dynid:terms fq="1" ', 1)
    )
    line = _refused(capsys, ["predict", "--model", str(bad), str(root / "held.csv"), "--out",
                             str(out)], out)  # fmt: skip
    assert "fq" in line and str(bad) in line
    # --out onto the log: refused, the log unchanged.
    before = (root / "held.csv").read_bytes()
    _refused(capsys, ["predict", "--model", "ur5", str(root / "held.csv"), "--out",
                      str(root / "held.csv")])  # fmt: skip
    assert (root / "held.csv").read_bytes() == before


def test_a_log_without_torques_gives_the_prediction_only(case, tmp_path, capsys):
    root, _ = case
    log = read_log(root / "held.csv")
    motion = tmp_path / "motion.csv"
    header = ["t", *(f"q_{j}" for j in log.joint_names)]
    np.savetxt(motion, np.column_stack([log.t, log.q]), delimiter=",", header=",".join(header),
               comments="")  # fmt: skip
    out, rep = tmp_path / "p.csv", tmp_path / "p.json"
    argv = ["predict", "--model", str(root / "id.urdf"), str(motion), "--out", str(out)]
    assert dynid([*argv, "--report", str(rep)]) == 0
    assert "prediction only" in capsys.readouterr().out
    assert json.loads(rep.read_text())["fit"] is None
    assert "residual_" not in out.read_text().splitlines()[0]
