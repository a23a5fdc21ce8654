"""examples/ur10e_dataset.py: the public UR10e dataset (Mamedov et al.) converted into dynid inputs.

The dataset is GitHub ``shamilmamedov/dynamic_calibration``; it states no licence, so it is not in
this repository: the tests that need it run when ``DYNID_UR10E_DATA`` names a checkout (or
/work/data/dynamic_calibration exists) and skip otherwise. The tests of the parsing helpers run on
small files they write themselves.
"""

from __future__ import annotations

import os
import runpy
from pathlib import Path

import numpy as np
import pytest

from dynid import load_robot, read_log
from dynid.cli import main as dynid

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = runpy.run_path(str(ROOT / "examples" / "ur10e_dataset.py"))
DEFAULT_CHECKOUT = Path("/work/data/dynamic_calibration")
JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
# The development case of the project issue "Real robot logs": the run and the validation run that
# the authors' main.m uses, and one more identification run held out.
TRAIN = "ur-20_02_10-30sec_12harm"
HELD_OUT = ("ur-20_01_17-ptp_10_points", "ur-20_02_12-40sec_12harm")
BROKEN = "ur-20_02_19_15harm50secLoad"
DEV_RUNS = (TRAIN, *HELD_OUT, BROKEN, "ur-20_02_19_14harm50sec")


def _checkout() -> Path | None:
    env = os.environ.get("DYNID_UR10E_DATA")
    path = Path(env) if env else DEFAULT_CHECKOUT
    return path if (path / "dataset_ur10e").is_dir() else None


needs_data = pytest.mark.skipif(
    _checkout() is None,
    reason="UR10e dataset not available: set DYNID_UR10E_DATA to a checkout of "
    "github.com/shamilmamedov/dynamic_calibration",
)


@pytest.fixture(scope="module")
def converted(tmp_path_factory):
    out = tmp_path_factory.mktemp("ur10e")
    infos = EXAMPLE["convert"](_checkout(), out, only=DEV_RUNS)
    return out, {i.name: i for i in infos}


# --- helpers, on files written here -----------------------------------------------------------


def _row(t, value=0.1, width=31):
    return ",".join([f"{t:.3f}"] + [f"{value:.6f}"] * (width - 1))


def test_read_run_keeps_the_longest_clean_block(tmp_path):
    # Like ur-20_02_19_15harm50secLoad.csv: a good first row, misparsed packets (huge numbers,
    # time stamps out of sequence), the run, and a last row cut short.
    lines = [_row(100.0), _row(3e3, 1e154), _row(0.0), _row(0.7932)]
    lines += [_row(101.0 + 0.01 * k) for k in range(50)]
    lines += [_row(101.5)[:40]]
    path = tmp_path / "run.csv"
    path.write_text("\n".join(lines) + "\n")
    values, lo, total, dropped = EXAMPLE["read_run"](path)
    assert (lo, total, values.shape) == (4, 55, (50, 31))
    assert np.allclose(values[:, 0], 101.0 + 0.01 * np.arange(50))
    assert len(dropped) == 5
    assert dropped[1].startswith("line 2: a value beyond")
    assert dropped[-1].startswith("line 55: ") and "fields instead of 31" in dropped[-1]


def test_read_run_refuses_a_file_without_two_good_rows(tmp_path):
    path = tmp_path / "run.csv"
    path.write_text(_row(1.0, 1e154) + "\n" + _row(2.0, np.inf) + "\n")
    with pytest.raises(EXAMPLE["DatasetError"], match="no two consecutive well-formed rows"):
        EXAMPLE["read_run"](path)


def test_sampling_stats_counts_steps_on_the_2ms_grid():
    # Steps of 10 and 12 ms (5 and 6 controller ticks), one of 2 ms, one 1 ms off the grid.
    steps = [0.010] * 6 + [0.012] * 3 + [0.002, 0.011]
    t = 5.0 + np.concatenate([[0.0], np.cumsum(steps)])
    q = np.zeros((t.size, 6))
    q[1:, 0] = np.cumsum(np.r_[0.0, 1e-4 * np.ones(t.size - 2)])
    stats = EXAMPLE["sampling_stats"](t, q)
    assert stats["steps_grid"] == {"1": 1, "5": 6, "6": 4}
    assert stats["steps_ms"] == {"2": 1, "10": 6, "11": 1, "12": 3}
    assert stats["off_grid"] == 1
    assert stats["repeated_q"] == 1 and stats["q_resolution"] == pytest.approx(1e-4)
    assert stats["rate"] == pytest.approx(11 / sum(steps))


def test_cli_names_a_checkout_without_runs(tmp_path, capsys):
    assert EXAMPLE["main"]([str(tmp_path), str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "no run files" in err and str(tmp_path) in err
    assert not (tmp_path / "out").exists()


# --- the dataset ----------------------------------------------------------------------------


@needs_data
def test_row_ranges_are_those_of_the_authors_scripts():
    ranges = EXAMPLE["author_row_ranges"](_checkout())
    assert ranges[TRAIN] == (635, 3510, "main.m")
    assert ranges["ur-20_01_17-ptp_10_points"] == (700, 4200, "main.m")
    assert ranges["ur-20_02_12-40sec_12harm"] == (500, 4460, "main.m")
    assert ranges["ur-20_02_19_14harm50sec"] == (195, 4966, "estimate_drive_gains.m")
    gains = EXAMPLE["read_drive_gains"](_checkout())
    assert np.all((gains > 8.0) & (gains < 11.0))


@pytest.mark.slow
@needs_data
def test_converted_urdf_loads_with_the_dataset_inertias(converted):
    out, _ = converted
    robot = load_robot(out / "ur10e.urdf")
    original = load_robot(_checkout() / "URe" / "urdf" / "ur10e.urdf")
    assert robot.joint_names == JOINTS
    for a, b in zip(robot.model.inertias, original.model.inertias, strict=True):
        assert np.array_equal(a.toDynamicParameters(), b.toDynamicParameters())
    assert robot.visual_model.ngeoms == 7
    assert all(Path(g.meshPath).is_file() for g in robot.visual_model.geometryObjects)


@needs_data
def test_stripped_urdf_has_no_meshes(tmp_path):
    urdf = EXAMPLE["convert_urdf"](_checkout(), tmp_path / "u.urdf", strip_meshes=True)
    assert "<mesh" not in urdf.read_text() and "<inertial>" in urdf.read_text()
    robot = load_robot(urdf)
    assert robot.joint_names == JOINTS
    paths = [g.meshPath for g in robot.visual_model.geometryObjects]
    assert not [p for p in paths if p.endswith((".dae", ".stl"))]


@needs_data
def test_converted_logs_read_back(converted):
    out, infos = converted
    gains = EXAMPLE["read_drive_gains"](_checkout())
    for name in DEV_RUNS:
        log = read_log(out / f"{name}.csv")
        info = infos[name]
        assert log.joint_names == JOINTS
        assert log.n_samples == info.rows[1] - info.rows[0] + 1
        assert log.t[0] == 0.0
        # UR controllers log at ~94 Hz here: steps of 5 or 6 ticks of 2 ms.
        assert 90.0 < info.stats["rate"] < 97.0
        assert 90.0 < 1.0 / np.mean(np.diff(log.t)) < 97.0
        assert f"i_{JOINTS[0]}" not in log.meta["ignored_columns"]  # read as Log.current
        table = np.genfromtxt(out / f"{name}.csv", delimiter=",", names=True)
        current = np.column_stack([table[f"i_{j}"] for j in JOINTS])
        assert np.array_equal(log.current, current)
        assert np.allclose(log.tau, current * gains, rtol=1e-9, atol=1e-9)
        assert np.all(np.abs(log.q) < 2 * np.pi)
    assert infos[TRAIN].rows == (635, 3510) and infos[TRAIN].rows_from == "main.m"
    assert infos[BROKEN].rows == (11, 6106) and infos[BROKEN].payload
    assert [d.split(":")[0] for d in infos[BROKEN].dropped] == [
        *(f"line {k}" for k in range(1, 11)),
        "line 6107",
    ]


def _identify(out: Path, tmp_path: Path, *extra: str) -> tuple[int, Path]:
    report = tmp_path / "report.json"
    code = dynid(
        ["identify", "--urdf", str(out / "ur10e.urdf"), str(out / f"{TRAIN}.csv"),
         "--out", str(tmp_path / "identified.urdf"), "--report", str(report),
         "--validate", *(str(out / f"{v}.csv") for v in HELD_OUT), *extra]
    )  # fmt: skip
    return code, report


@pytest.mark.slow
@needs_data
def test_identify_with_the_defaults_runs(converted, tmp_path):
    """The ~94 Hz controller log identifies with the defaults; the data quality is reported."""
    import json

    out, _ = converted
    code, report = _identify(out, tmp_path)
    data = json.loads(report.read_text())
    quality = data["data_quality"]["logs"][0]
    assert 90 < quality["rate"] < 97 and quality["gaps"] == 0 and quality["segments_kept"] == 1
    assert data["data_quality"]["training_samples_used"] == 1.0
    # Joint 1 and the wrists are mostly friction: without a friction model the fit is poor, and
    # the self-check refuses to write it (exit 2) rather than write a model no better than the
    # input URDF.
    check = data["self_check"]
    assert code == (0 if check["passed"] else 2)


@needs_data
def test_identify_with_friction_predicts_held_out_torques(converted, tmp_path):
    import json

    out, _ = converted
    code, report = _identify(
        out, tmp_path, "--filter", "harris:12:4", "--friction", "viscous+coulomb", "--armature"
    )
    assert code == 0
    total = json.loads(report.read_text())["validation_total"]
    # Measured 4.5 % held out (input URDF: 37.5 %); joint 1 and the wrists are mostly friction.
    assert total["relative_rms"] < 0.07
    assert total["prior_relative_rms"] > 0.3


# --- the development case of "One identified model" --------------------------------------------
# Identified on 50sec_12harm (rows 355-5090, as the authors' main.m), validated on ptp_10_points
# (700-4200) and 15harm50sec (101-5070), with the defaults.
MODEL_CASE = {
    "ur-20_02_12-50sec_12harm": (355, 5090),
    "ur-20_01_17-ptp_10_points": (700, 4200),
    "ur-20_02_19_15harm50sec": (101, 5070),
}


@pytest.fixture(scope="module")
def model_case(tmp_path_factory):
    import json

    out = tmp_path_factory.mktemp("ur10e_model")
    info = {i.name: i for i in EXAMPLE["convert"](_checkout(), out, only=tuple(MODEL_CASE))}
    gains = np.array(json.loads((out / "runs.json").read_text())["drive_gains"])
    for name, rows in MODEL_CASE.items():
        EXAMPLE["convert_run"](_checkout() / info[name].source, out / f"{name}.csv", list(JOINTS),
                               gains, rows=rows)  # fmt: skip
    train, *held = (str(out / f"{n}.csv") for n in MODEL_CASE)
    argv = ["identify", "--urdf", str(out / "ur10e.urdf"), train, "--out", str(out / "id.urdf")]
    assert dynid([*argv, "--report", str(out / "r.json"), "--validate", *held]) == 0
    return out, json.loads((out / "r.json").read_text()), held


@pytest.mark.slow
@needs_data
def test_the_written_model_predicts_the_held_out_logs(model_case, capsys):
    import json

    out, report, held = model_case
    for fit in report["validation"]:
        assert fit["relative_rms"] < 0.04  # the whole model (measured 3.87 %, 3.61 %)
        assert fit["standard_relative_rms"] < 0.055  # the URDF alone (measured 4.91 %, 4.61 %)
    # dynid predict with the model file reproduces the report's figures.
    for log, fit in zip(held, report["validation"], strict=True):
        rep = out / "p.json"
        argv = ["predict", "--model", str(out / "id.urdf"), log, "--out", str(out / "p.csv")]
        assert dynid([*argv, "--report", str(rep)]) == 0
        got = json.loads(rep.read_text())["fit"]["relative_rms"]
        assert got == pytest.approx(fit["relative_rms"], rel=1e-9)
    capsys.readouterr()


@pytest.mark.slow
@needs_data
def test_the_masses_stay_at_the_urdfs_where_the_data_are_silent(model_case):
    out, report, _ = model_case
    urdf = load_robot(out / "ur10e.urdf")
    values = {p["name"]: p for p in report["parameters"]}
    links = [n[: -len(".m")] for n in values if n.endswith(".m")]
    for j, link in enumerate(links):
        ratio = values[f"{link}.m"]["value"] / urdf.model.inertias[j + 1].mass
        # Link 1 turns about a vertical axis: its mass moves no torque (the null space).
        assert abs(ratio - 1.0) < (0.02 if j == 0 else 0.10), (link, ratio)
    assert values[f"{links[0]}.m"]["source"] == "input model"
