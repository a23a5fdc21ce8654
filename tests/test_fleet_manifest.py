"""The fleet manifest and the drift score, without a cluster (plain inputs, exact answers)."""

from __future__ import annotations

import math
import os

import pytest

from dynid.exceptions import InputError
from dynid.fleet.drift import detect_drift, is_joint_term
from dynid.fleet.item import ItemRecord
from dynid.fleet.manifest import ItemOptions, read_manifest


@pytest.fixture
def files(tmp_path):
    (tmp_path / "logs").mkdir()
    for name in ("a.csv", "b.csv", "held.csv"):
        (tmp_path / "logs" / name).write_text("t\n0\n")
    (tmp_path / "robot.urdf").write_text("<robot name='r'/>")
    return tmp_path


def write(root, text):
    path = root / "manifest.csv"
    path.write_text(text)
    return path


def test_paths_are_relative_to_the_manifest_and_options_default(files, monkeypatch):
    monkeypatch.chdir("/")
    path = write(
        files,
        "robot,urdf,log,date,validate,friction,armature,max_gap\n"
        "r1,robot.urdf,logs/a.csv;logs/b.csv,2026-03-01,logs/held.csv,viscous,yes,4\n"
        "r2,ur5,logs/a.csv,2026-03-02T08:30+02:00,,,,\n",
    )
    one, two = read_manifest(path, ItemOptions(friction="coulomb", filter="harris:50:3")).items
    assert one.urdf == str(files / "robot.urdf")
    assert one.logs == (str(files / "logs" / "a.csv"), str(files / "logs" / "b.csv"))
    assert one.log == "logs/a.csv;logs/b.csv" and one.validate == (str(files / "logs/held.csv"),)
    assert (one.options.friction, one.options.armature, one.options.max_gap) == ("viscous", True, 4)
    assert one.options.filter == "harris:50:3"  # the default, cell absent
    assert two.urdf == "ur5" and two.options.friction == "coulomb"
    assert two.date_text == "2026-03-02T06:30:00"  # in UTC
    assert one.key != two.key and one.key.startswith("r1_20260301")


def test_the_key_changes_with_a_log_file_and_stays_otherwise(files):
    path = write(files, "robot,urdf,log,date\nr1,ur5,logs/a.csv,2026-03-01\n")
    key = read_manifest(path).items[0].key
    assert read_manifest(path).items[0].key == key
    os.utime(files / "logs" / "a.csv", ns=(1, 1))
    assert read_manifest(path).items[0].key != key


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("robot,urdf,log,date\n", "has no rows"),
        ("robot,urdf,log,date\nr1,missing.urdf,logs/a.csv,2026-03-01\n", "row 2, column urdf"),
        ("robot,urdf,log,date\nr1,ur5,,2026-03-01\n", "row 2, column log: empty cell"),
        ("robot,urdf,log,date,armature\nr1,ur5,logs/a.csv,2026-03-01,maybe\n", "column armature"),
        ("robot,urdf,log,date,filter\nr1,ur5,logs/a.csv,2026-03-01,harris:x\n", "column filter"),
        ("robot,urdf,log,date,max_gap\nr1,ur5,logs/a.csv,2026-03-01,0.5\n", "column max_gap"),
        ("robot,urdf,log,date\nr1,ur5,logs/a.csv,2026-03-01,extra\n", "more cells than columns"),
        (
            "robot,urdf,log,date\nr1,ur5,logs/a.csv,2026-03-01\nr1,ur5,logs/a.csv,2026-03-01\n",
            "row 3: repeats row 2",
        ),
    ],
)
def test_bad_manifests_name_the_row_and_column(files, text, expected):
    with pytest.raises(InputError, match=r"manifest\.csv") as caught:
        read_manifest(write(files, text))
    assert expected in str(caught.value) and "\n" not in str(caught.value)


def record(date, fv, std, status="ok", robot="r", names=("j1.fv", "link.m")):
    return ItemRecord(
        key=f"{robot}{date}",
        robot=robot,
        date=date,
        log="x.csv",
        status=status,
        names=names,
        theta=(fv, 1.0),
        std=(std, 0.001),
    )


def test_drift_scores_consecutive_dates_in_combined_standard_errors():
    records = [
        record("2026-03-01", 1.6, 0.1),  # listed first, dated last
        record("2026-01-01", 1.0, 0.1),
        record("2026-02-01", 1.0, 0.05, status="error"),  # skipped
        record("2026-02-15", 1.02, 0.1),
        record("2026-01-01", 5.0, 0.1, robot="other"),  # alone: nothing to compare
    ]
    drifts = detect_drift(records, sigma=3.0)
    assert [(d.date_from, d.date_to) for d in drifts] == [
        ("2026-01-01", "2026-02-15"),
        ("2026-02-15", "2026-03-01"),
    ]
    assert all(d.parameter == "j1.fv" for d in drifts)  # joint terms only by default
    assert drifts[0].z == pytest.approx(0.02 / math.hypot(0.1, 0.1))
    assert drifts[1].z == pytest.approx(0.58 / math.hypot(0.1, 0.1)) and drifts[1].flagged
    assert not drifts[0].flagged
    both = detect_drift(records, parameters="all")
    assert {d.parameter for d in both} == {"j1.fv", "link.m"}


def test_parameters_without_a_finite_standard_error_are_not_scored():
    records = [record("2026-01-01", 1.0, math.inf), record("2026-02-01", 9.0, 0.1)]
    assert detect_drift(records) == []


def test_joint_terms_are_told_from_body_parameters():
    assert is_joint_term("elbow_joint.fc_load_motoring") and is_joint_term("j.armature")
    assert not is_joint_term("forearm_link.Ixx") and not is_joint_term("fv")
