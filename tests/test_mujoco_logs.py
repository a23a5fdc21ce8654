"""The MuJoCo log generator of benchmarks/mujoco_drives.py against MuJoCo itself.

Skipped without mujoco or a menagerie checkout ($DYNID_MENAGERIE or /work/data/mujoco_menagerie).
"""

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pytest

mujoco = pytest.importorskip("mujoco")

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "_mujoco_logs.py"
_SPEC = importlib.util.spec_from_file_location("_mujoco_logs", _PATH)
ml = importlib.util.module_from_spec(_SPEC)
sys.modules["_mujoco_logs"] = ml
_SPEC.loader.exec_module(ml)

try:
    MENAGERIE = ml.find_menagerie()
except FileNotFoundError as err:
    pytest.skip(str(err), allow_module_level=True)

# What menagerie's MJCF files say (armature, damping per arm joint).
PUBLISHED = {
    "ur5e": ([0.1] * 6, [200.0, 200.0, 200.0, 15.0, 15.0, 15.0]),
    "panda": ([0.1] * 7, [1.0] * 7),
}


def _model(name):
    spec = ml.ARMS[name]
    return spec, mujoco.MjModel.from_xml_string(ml.arm_mjcf(spec, MENAGERIE))


@pytest.mark.parametrize("name", ["ur5e", "panda"])
def test_urdf_is_the_mjcf_rigid_body(name, tmp_path):
    from dynid import load_robot

    spec, model = _model(name)
    params = ml.joint_parameters(model, spec.joints)
    armature, damping = PUBLISHED[name]
    assert params["armature"] == pytest.approx(armature)
    assert params["damping"] == pytest.approx(damping)
    assert params["frictionloss"] == pytest.approx(list(spec.frictionloss))
    assert model.nv == len(spec.joints)  # the Panda's fingers are locked
    n = model.nv
    limits = {"effort": [99.0] * n, "velocity": [3.0] * n}
    urdf = ml.write_urdf(model, tmp_path / "a.urdf", name=name, **limits)
    assert ml.check_urdf(model, urdf) < 1e-9
    assert list(load_robot(urdf).joint_names) == list(spec.joints)


def test_ur5e_log_obeys_the_integrator(tmp_path):
    """Euler with implicit damping: τ = M q̈ + c + D(q̇ + h q̈) − f, with |f| ≤ frictionloss."""
    from dynid.logs import Log, read_log, write_log

    spec, model = _model("ur5e")
    traj = ml.Multisine.random(spec, 1.0, seed=3)
    log = ml.simulate(model, spec, traj, 1.0, seed=3)
    h = model.opt.timestep
    damping = np.asarray(ml.joint_parameters(model, spec.joints)["damping"])
    scale = np.max(np.abs(log.tau_true))
    assert np.max(np.abs(log.implicit_damping - h * damping * log.ddq_true)) < 1e-9 * scale
    assert np.all(np.abs(log.friction) <= np.asarray(spec.frictionloss) * (1 + 1e-9))
    lsb = 2 * np.pi / 2**ml.ENCODER_BITS
    assert np.max(np.abs(log.q - log.q_true)) <= 0.5 * lsb * (1 + 1e-9)
    assert np.std(log.tau - log.tau_true) == pytest.approx(ml.TORQUE_NOISE, rel=0.05)
    assert np.diff(log.t) == pytest.approx(2 * h)
    path = write_log(Log(log.t, spec.joints, log.q, log.tau), tmp_path / "log.csv")
    back = read_log(path)
    assert back.joint_names == spec.joints
    np.testing.assert_array_equal(back.q, log.q)


def test_case_truth_through_dynid(tmp_path):
    case = ml.make_case("panda", tmp_path / "panda", duration=3.0)
    for f in (case.urdf, case.perturbed, case.train, case.held, case.held_truth, case.mjcf):
        assert f.is_file()
    assert case.truth["urdf_vs_mj_inverse"] < 1e-9
    figs = ml.held_out_figures(
        case,
        "harris:20:4",
        {
            "truth": ml.true_parameters(case),
            "rigid body only": ml.true_parameters(case)
            | {f"{j}.{p}": 0.0 for j in case.joints for p in ("armature", "fv", "fc")},
        },
    )
    # The truth's error is the stick–slip the tanh model cannot follow: far below the error of
    # the rigid body alone, and mostly on the samples where a joint is nearly still.
    assert figs["truth"]["relative_rms"] < 0.2 * figs["rigid body only"]["relative_rms"]
    assert figs["truth"]["moving_relative_rms"] < figs["truth"]["relative_rms"]
