"""``dynid identify`` through ``main([...])``: a good run, and every bad input of issue 5 §4.

Every bad input must give exit code 2, one line on stderr naming the file and what is wrong, no
traceback, no output file, and inputs byte-identical (hashed before and after).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynid import load_robot, read_log
from dynid.cli import main
from dynid.dynamics.rigid import inverse_dynamics
from dynid.logs import Log, write_log
from dynid.model.robot import bundled_model_path
from dynid.model.urdf_writer import body_parameters
from dynid.simulation.measurement import Measurement
from dynid.simulation.simulator import default_setpoint, simulate

JOINTS = ("joint1", "joint2", "joint3", "joint4")
# A fixed filter keeps these tests fast; the automatic choice is exercised by the acceptance tests.
FILTER = "harris:200:6"


@pytest.fixture(scope="module")
def arm4_logs(tmp_path_factory):
    """Two 4 s arm4 logs (training and held-out, different seeds), 16-bit A/D + 1 LSB noise."""
    robot = load_robot("arm4")
    logs = {}
    for seed in (0, 1):
        sp = default_setpoint(robot, "fourier", 4.0, seed=seed)
        logs[seed] = simulate(robot, sp, 4.0, seed=seed)
    return logs


@pytest.fixture
def case(tmp_path, arm4_logs):
    """A working directory with arm4.urdf, train.csv and val.csv."""
    shutil.copy(bundled_model_path("arm4"), tmp_path / "arm4.urdf")
    write_log(arm4_logs[0], tmp_path / "train.csv")
    write_log(arm4_logs[1], tmp_path / "val.csv")
    return tmp_path


def hashes(directory: Path) -> dict[str, str]:
    return {
        str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(directory.rglob("*"))
        if p.is_file()
    }


def run(capsys, *argv):
    code = main(["identify", *argv])
    out = capsys.readouterr()
    return code, out.out, out.err


def expect_error(capsys, case, argv, *needles, out="out.urdf"):
    """Run ``argv``; check exit 2, one line naming what is wrong, nothing written, inputs kept."""
    before = hashes(case)
    code, _, stderr = run(
        capsys, *argv, "--out", str(case / out), "--report", str(case / "report.json")
    )
    assert code == 2, stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    assert lines[0].startswith("dynid identify: error: ")
    assert "Traceback" not in stderr
    for needle in needles:
        assert needle in lines[0], lines[0]
    after = hashes(case)
    assert after == before, "an input changed or an output was written"
    return lines[0]


# --------------------------------------------------------------------------------------------
# A good run.


@pytest.mark.slow
def test_identifies_writes_urdf_report_and_plots(case, capsys):
    out, rep, plots = case / "id.urdf", case / "report.json", case / "plots"
    before = hashes(case)
    code, stdout, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--validate",
        str(case / "val.csv"),
        "--out",
        str(out),
        "--report",
        str(rep),
        "--filter",
        FILTER,
        "--plots",
        str(plots),
    )
    assert code == 0, stderr
    assert stderr == ""  # not a terminal: no progress bar
    after = hashes(case)
    for name, digest in before.items():
        assert after[name] == digest
    assert {"id.urdf", "report.json", "plots/torque_fit.png", "plots/parameters.png"} <= set(after)
    # The table: filter, base parameters, per-joint training and validation figures.
    assert "filter: regressive-harris(M=200,n=6)" in stdout
    assert "base parameters:" in stdout and "validation" in stdout
    for joint in JOINTS:
        assert joint in stdout
    report = json.loads(rep.read_text())
    assert report["method"] == "consistent" and report["physically_consistent"] is True
    assert report["filter"]["name"] == "regressive-harris(M=200,n=6)"
    assert len(report["base_parameters"]) == report["rank"]
    assert report["validation"][0]["sources"] == [str(case / "val.csv")]
    assert report["outputs"]["model"] == str(out)
    # The held-out torques are predicted to well under 1 % (arm4, 16-bit + 1 LSB); the input URDF
    # is the true model here, so its figures are the noise floor of this comparison.
    val = report["validation_total"]
    assert val["relative_rms"] < 0.01
    assert val["truth_relative_rms"] < 0.01
    # The written URDF, read back by Pinocchio, has exactly the identified bodies.
    theta = np.array([p["value"] for p in report["parameters"]])
    got = body_parameters(load_robot(out).model).reshape(-1)
    np.testing.assert_allclose(got, theta[: got.size], rtol=1e-9, atol=1e-9 * np.abs(theta).max())


def test_library_call_equals_cli(case, capsys):
    from dynid import identify_robot

    rep = identify_robot(case / "arm4.urdf", [case / "train.csv"], filter=FILTER)
    code, stdout, _ = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--out",
        str(case / "id.urdf"),
        "--filter",
        FILTER,
    )
    assert code == 0
    assert rep.outputs == {}  # nothing requested, nothing written
    assert not (case / "report.json").exists()
    # Same data, same filter: the same estimate as the command line's URDF.
    got = body_parameters(load_robot(case / "id.urdf").model)
    np.testing.assert_allclose(got, rep.body_parameters, rtol=1e-9, atol=1e-9 * np.abs(got).max())
    assert f"{100 * rep.training.relative_rms:.4g}" in stdout


def test_friction_goes_into_the_urdf(case, capsys):
    out = case / "id.urdf"
    code, _, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--out",
        str(out),
        "--filter",
        FILTER,
        "--friction",
        "viscous",
    )
    assert code == 0, stderr
    model = load_robot(out).model
    # arm4 is simulated without friction: the identified (non-negative) damping is small.
    assert np.all(np.asarray(model.damping) >= 0)
    assert np.all(np.asarray(model.damping) < 1.0)
    assert "damping=" in out.read_text()


# --------------------------------------------------------------------------------------------
# Bad input (issue 5 §4).


def test_missing_log_file(case, capsys):
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(case / "nope.csv")],
        "nope.csv",
        "no such",
    )


def test_missing_urdf(case, capsys):
    expect_error(
        capsys, case, ["--urdf", str(case / "nope.urdf"), str(case / "train.csv")], "nope.urdf"
    )


@pytest.mark.parametrize(
    "content, needle",
    [
        (b"", "empty"),
        (b"this is not xml\n", "not a valid URDF"),
        ("truncated", "not a valid URDF"),
        (b'<?xml version="1.0"?>\n<html><body/></html>\n', "not a URDF"),
    ],
)
def test_malformed_or_truncated_urdf(case, capsys, content, needle):
    bad = case / "bad.urdf"
    if content == "truncated":
        text = (case / "arm4.urdf").read_bytes()
        content = text[: len(text) // 2]
    bad.write_bytes(content)
    expect_error(capsys, case, ["--urdf", str(bad), str(case / "train.csv")], "bad.urdf", needle)


def test_floating_base_robot(case, capsys):
    text = (case / "arm4.urdf").read_text()
    floating = text.replace(
        '<robot name="arm4">',
        '<robot name="arm4">\n  <link name="world"/>\n  <joint name="float" type="floating">\n'
        '    <parent link="world"/>\n    <child link="base_link"/>\n  </joint>',
    )
    (case / "floating.urdf").write_text(floating)
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "floating.urdf"), str(case / "train.csv")],
        "floating.urdf",
        "floating base",
    )


@pytest.mark.parametrize(
    "content, needles",
    [
        (b"", ["empty"]),
        (bytes(range(256)) * 8, ["binary"]),
    ],
)
def test_empty_or_binary_log(case, capsys, content, needles):
    (case / "bad.csv").write_bytes(content)
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(case / "bad.csv")],
        "bad.csv",
        *needles,
    )


def edit_csv(case, name, edit):
    lines = (case / "train.csv").read_text().splitlines()
    lines = edit(lines)
    (case / name).write_text("\n".join(lines) + "\n")
    return case / name


def set_cell(lines, row, column, value):
    header = lines[0].split(",")
    col = header.index(column)
    cells = lines[row].split(",")
    cells[col] = value
    lines[row] = ",".join(cells)
    return lines


def test_text_in_a_number(case, capsys):
    bad = edit_csv(case, "bad.csv", lambda ls: set_cell(ls, 7, "tau_joint2", "1.2.3"))
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(bad)],
        "bad.csv",
        "tau_joint2",
        "line 8",
    )


@pytest.mark.parametrize("value", ["nan", "inf", "-inf"])
def test_nan_or_inf_names_row_and_column(case, capsys, value):
    bad = edit_csv(case, "bad.csv", lambda ls: set_cell(ls, 100, "q_joint3", value))
    msg = expect_error(
        capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], "bad.csv", "joint3"
    )
    assert "100" in msg or "101" in msg  # data row 100 is line 101 of the file


def drop_columns(prefix):
    def edit(lines):
        header = lines[0].split(",")
        keep = [i for i, h in enumerate(header) if not h.startswith(prefix)]
        return [",".join(line.split(",")[i] for i in keep) for line in lines]

    return edit


@pytest.mark.parametrize("prefix, needle", [("tau_", "tau_"), ("q_", "q_")])
def test_no_torque_or_no_position_columns(case, capsys, prefix, needle):
    bad = edit_csv(case, "bad.csv", drop_columns(prefix))
    expect_error(capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], "bad.csv", needle)


def test_joint_names_that_do_not_match(case, capsys):
    bad = edit_csv(case, "bad.csv", lambda ls: [ls[0].replace("joint4", "wrist"), *ls[1:]])
    msg = expect_error(
        capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], "bad.csv", "joint4"
    )
    assert "wrist" in msg


def test_duplicated_columns(case, capsys):
    def dup(lines):
        header = lines[0].split(",")
        col = header.index("q_joint2")
        return [line + "," + line.split(",")[col] for line in lines]

    bad = edit_csv(case, "bad.csv", dup)
    expect_error(capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], "bad.csv", "q_joint2")


@pytest.mark.parametrize("kind", ["backwards", "duplicated"])
def test_time_backwards_or_duplicated(case, capsys, kind):
    def edit(lines):
        t_prev = lines[50].split(",")[0]
        t_here = float(t_prev) - 0.0005 if kind == "backwards" else float(t_prev)
        return set_cell(lines, 51, "t", repr(t_here))

    bad = edit_csv(case, "bad.csv", edit)
    msg = expect_error(capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], "bad.csv")
    assert "51" in msg or "52" in msg


@pytest.mark.parametrize("spec", ["harris:200:4", "auto"])
def test_log_shorter_than_the_filter_window(case, capsys, spec):
    bad = edit_csv(case, "short.csv", lambda ls: ls[:31])  # 30 samples
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(bad), "--filter", spec],
        "short.csv",
        "30 samples",
    )


def test_validation_log_errors_are_reported_before_identifying(case, capsys):
    bad = edit_csv(case, "badval.csv", lambda ls: set_cell(ls, 9, "tau_joint1", "oops"))
    expect_error(
        capsys,
        case,
        [
            "--urdf",
            str(case / "arm4.urdf"),
            str(case / "train.csv"),
            "--validate",
            str(bad),
            "--filter",
            FILTER,
        ],
        "badval.csv",
    )


@pytest.mark.parametrize("target", ["arm4.urdf", "train.csv", "val.csv"])
def test_out_equal_to_an_input(case, capsys, target):
    argv = [
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--validate",
        str(case / "val.csv"),
    ]
    expect_error(capsys, case, argv, target, "input", out=target)


def test_report_equal_to_an_input(case, capsys):
    before = hashes(case)
    code, _, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--out",
        str(case / "out.urdf"),
        "--report",
        str(case / "train.csv"),
    )
    assert code == 2 and "train.csv" in stderr and len(stderr.strip().splitlines()) == 1
    assert hashes(case) == before


def test_out_in_a_missing_directory(case, capsys):
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(case / "train.csv")],
        "does not exist",
        out="nowhere/out.urdf",
    )


@pytest.mark.parametrize("spec", ["harris:x:4", "wobbly:3:2"])
def test_bad_filter_spec(case, capsys, spec):
    expect_error(
        capsys,
        case,
        ["--urdf", str(case / "arm4.urdf"), str(case / "train.csv"), "--filter", spec],
        spec,
    )


def still_log(tmp_path):
    """arm4 with joint4 held still at 0.3 rad (exact torques of the full model), as CSV."""
    full = load_robot("arm4")
    held = load_robot("arm4", lock={"joint4": 0.3})
    sp = default_setpoint(held, "fourier", 4.0, seed=3)
    log3 = simulate(held, sp, 4.0, measurement=Measurement.exact(), seed=3)
    k = log3.n_samples
    q = np.column_stack([log3.q_true, np.full(k, 0.3)])
    dq = np.column_stack([log3.dq, np.zeros(k)])
    ddq = np.column_stack([log3.ddq, np.zeros(k)])
    data = full.model.createData()
    tau = np.array(
        [pin.rnea(full.model, data, a, b, c) for a, b, c in zip(q, dq, ddq, strict=True)]
    )
    np.testing.assert_allclose(tau[:, :3], log3.tau_true, rtol=1e-9, atol=1e-9)
    qm, taum, _ = Measurement().apply(full, q, tau, rng=3)
    log = Log(t=log3.t, joint_names=JOINTS, q=qm, tau=taum, dq=dq, ddq=ddq, q_true=q, tau_true=tau)
    write_log(log, tmp_path / "still.csv")
    shutil.copy(bundled_model_path("arm4"), tmp_path / "arm4.urdf")
    return tmp_path / "still.csv"


def test_joint_that_never_moves_is_a_warning(tmp_path, capsys):
    """joint4 held still: a warning; the other joints' parameters are still identified."""
    still_log(tmp_path)
    out, rep = tmp_path / "id.urdf", tmp_path / "r.json"
    code, stdout, stderr = run(
        capsys,
        "--urdf",
        str(tmp_path / "arm4.urdf"),
        str(tmp_path / "still.csv"),
        "--out",
        str(out),
        "--report",
        str(rep),
        "--filter",
        FILTER,
    )
    assert code == 0, stderr
    report = json.loads(rep.read_text())
    assert any("joint4" in w and "moves" in w for w in report["warnings"])
    assert "warning: joint joint4" in stdout
    nrmse = [j["nrmse"] for j in report["training"]["joints"]]
    assert max(nrmse[:3]) < 0.01  # the moving joints are still fitted
    # The identified URDF reproduces the true torques of the moving joints along the true motion.
    robot, log = load_robot(out), read_log(tmp_path / "still.csv")
    tau = inverse_dynamics(robot.model, robot.model.createData(), log.q_true, log.dq, log.ddq)
    err = np.linalg.norm(tau[:, :3] - log.tau_true[:, :3]) / np.linalg.norm(log.tau_true[:, :3])
    assert err < 0.01


def test_joint_map_renames_log_joints(case, capsys):
    renamed = edit_csv(case, "renamed.csv", lambda ls: [ls[0].replace("joint", "arm_j"), *ls[1:]])
    maps = [f"arm_j{i}=joint{i}" for i in range(1, 5)]
    code, stdout, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(renamed),
        "--out",
        str(case / "id.urdf"),
        "--filter",
        FILTER,
        "--joint-map",
        ",".join(maps[:2]),
        "--joint-map",
        ",".join(maps[2:]),
    )
    assert code == 0, stderr
    assert "joint4" in stdout
    # Without the map the names do not match: one line listing them.
    before = hashes(case)
    code, _, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(renamed),
        "--out",
        str(case / "id2.urdf"),
        "--filter",
        FILTER,
    )
    assert code == 2 and "arm_j1" in stderr and len(stderr.strip().splitlines()) == 1
    assert hashes(case) == before


def test_lock_removes_a_joint(tmp_path, capsys):
    """joint4 held still and locked: three joints identified; arm4's URDF cannot take them.

    The writer keeps the locked link's inertial and subtracts it from the identified body of
    joint3; arm4's link3 is a point mass, so the remainder is on the boundary of physical bodies
    and estimation noise pushes it out: a one-line error and no URDF (the report is written).
    """
    still = still_log(tmp_path)
    rep, out = tmp_path / "r.json", tmp_path / "id.urdf"
    from dynid import identify_robot

    robot = load_robot(tmp_path / "arm4.urdf", lock={"joint4": 0.3})
    report = identify_robot(robot, [still], filter=FILTER)
    assert report.joint_names == ("joint1", "joint2", "joint3")
    assert dict(report.locked) == {"joint4": 0.3}
    assert report.training.relative_rms < 0.01
    before = hashes(tmp_path)
    code, _, stderr = run(
        capsys,
        "--urdf",
        str(tmp_path / "arm4.urdf"),
        str(still),
        "--out",
        str(out),
        "--report",
        str(rep),
        "--filter",
        FILTER,
        "--lock",
        "joint4=0.3",
    )
    assert code == 2 and len(stderr.strip().splitlines()) == 1
    assert "locked links (joint4)" in stderr and "id.urdf" in stderr
    # The identification is valid: the report is written, the URDF is not; inputs unchanged.
    after = hashes(tmp_path)
    assert {k: after[k] for k in before} == before
    assert set(after) - set(before) == {"r.json"}
    assert "not written" in " ".join(json.loads(rep.read_text())["warnings"])


def test_ols_estimate_that_is_not_physical_keeps_the_report(case, capsys):
    rep = case / "r.json"
    code, stdout, stderr = run(
        capsys,
        "--urdf",
        str(case / "arm4.urdf"),
        str(case / "train.csv"),
        "--out",
        str(case / "id.urdf"),
        "--report",
        str(rep),
        "--filter",
        FILTER,
        "--estimator",
        "ols",
    )
    assert code == 2 and len(stderr.strip().splitlines()) == 1
    assert "not physical" in stderr and "--estimator consistent" in stderr
    assert "base parameters:" in stdout  # the table is still shown
    assert not (case / "id.urdf").exists()
    report = json.loads(rep.read_text())
    assert report["method"] == "ols" and "model" not in report["outputs"]


def _columns(lines, prefix, fn):
    """Apply ``fn`` to every cell of the columns whose name starts with ``prefix``."""
    header = lines[0].split(",")
    cols = [i for i, h in enumerate(header) if h.startswith(prefix)]
    out = [lines[0]]
    for line in lines[1:]:
        cells = line.split(",")
        for c in cols:
            cells[c] = fn(cells[c])
        out.append(",".join(cells))
    return out


@pytest.mark.parametrize(
    ("name", "edit", "needle"),
    [
        ("zero_torque.csv", lambda ls: _columns(ls, "tau_", lambda v: "0"), "torque"),
        (
            "degrees.csv",
            lambda ls: _columns(ls, "q_", lambda v: repr(float(v) * 57.29578)),
            "degree",
        ),
        (
            "still.csv",
            lambda ls: [
                ls[0],
                *[",".join([r.split(",")[0], *ls[1].split(",")[1:]]) for r in ls[1:]],
            ],
            "",
        ),
    ],
)
def test_export_mistakes_that_still_parse_are_refused(case, capsys, name, edit, needle):
    """Torques all zero, positions in degrees, a robot that never moved: exit 2, one line."""
    bad = edit_csv(case, name, edit)
    expect_error(capsys, case, ["--urdf", str(case / "arm4.urdf"), str(bad)], name, needle)


def test_repeated_validate_options_add_up():
    # `--validate A --validate B` uses both logs (argparse's default would keep only B).
    from dynid.cli import build_parser

    args = build_parser("identify").parse_args(
        [
            "identify",
            "--urdf",
            "arm4",
            "x.csv",
            "--out",
            "o.urdf",
            "--validate",
            "a.csv",
            "--validate",
            "b.csv",
            "c.csv",
        ]
    )
    assert args.validate == ["a.csv", "b.csv", "c.csv"]
    payload = build_parser("payload").parse_args(
        [
            "payload",
            "--urdf",
            "ur5",
            "x.csv",
            "--link",
            "tool0",
            "--out",
            "o.urdf",
            "--validate",
            "a.csv",
            "--validate",
            "b.csv",
        ]
    )
    assert payload.validate == ["a.csv", "b.csv"]
