"""A plain CSV (or column NPZ) with other column names, read through one column mapping."""

import numpy as np
import pytest

from dynid.exceptions import JointMismatchError, LogFormatError
from dynid.logs import Log, ReaderOptions, read_log, write_log

JOINTS = ("shoulder", "elbow")


def reference(k=40, seed=0):
    rng = np.random.default_rng(seed)
    return Log(
        t=np.arange(k) * 2e-3,
        joint_names=JOINTS,
        q=rng.normal(size=(k, 2)),
        tau=rng.normal(size=(k, 2)),
        current=rng.normal(size=(k, 2)),
    )


def write_table(path, header, columns, delimiter=","):
    rows = np.column_stack(columns)
    lines = [delimiter.join(header)] + [delimiter.join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return path


def test_prefixes_and_the_time_column_under_other_names(tmp_path):
    log = reference()
    header = ["stamp", "pos_shoulder", "pos_elbow", "eff_shoulder", "eff_elbow", "amps_shoulder"]
    header += ["amps_elbow", "t", "q_cmd"]  # a 't' and a 'q_' column the mapping displaces
    path = write_table(
        tmp_path / "export.csv",
        header,
        [log.t, log.q, log.tau, log.current, np.zeros(log.n_samples), np.ones(log.n_samples)],
    )
    columns = {"time": "stamp", "q_": "pos_", "tau_": "eff_", "i_": "amps_"}
    back = read_log(path, ReaderOptions(columns=columns))
    assert back.joint_names == JOINTS
    for name in ("t", "q", "tau", "current"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert back.meta["ignored_columns"] == ["t", "q_cmd"]
    # The same log as the standard layout's file gives.
    standard = read_log(write_log(log, tmp_path / "standard.csv"))
    np.testing.assert_array_equal(standard.q, back.q)


def test_whole_columns_name_joints_that_the_file_spells_otherwise(tmp_path):
    log = reference()
    path = write_table(
        tmp_path / "export.txt",
        ["Time [s]", "Position 1 [rad]", "Position 2 [rad]", "Torque 1 [Nm]", "Torque 2 [Nm]"],
        [log.t, log.q, log.tau],
        delimiter=";",
    )
    columns = {
        "time": "Time",
        "q_shoulder": "Position 1",
        "q_elbow": "Position 2",
        "tau_shoulder": "Torque 1",
        "tau_elbow": "Torque 2",
    }
    back = read_log(path, columns=columns)
    assert back.joint_names == JOINTS
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)


def test_a_mapping_that_does_not_fit_is_one_line_naming_the_file_and_the_column(tmp_path):
    log = reference()
    path = write_table(tmp_path / "log.csv", ["t", "pos_a", "eff_a"], [log.t, log.q[:, 0],
                       log.tau[:, 0]])  # fmt: skip
    cases = [
        ({"time": "stamp", "q_": "pos_", "tau_": "eff_"}, "no column stamp for the time [s]"),
        ({"q_": "position_", "tau_": "eff_"}, "no column position_<joint> for the q_<joint>"),
        ({"q_": "pos_", "tau_a": "torque_a"}, "no column torque_a for tau_a"),
    ]
    for columns, message in cases:
        with pytest.raises(LogFormatError) as info:
            read_log(path, columns=columns)
        text = str(info.value)
        assert text.startswith(f"{path}: {message}") and "\n" not in text, text
        assert "found: t, pos_a, eff_a" in text
    # A joint without its torque column: the message speaks the file's prefixes.
    path = write_table(tmp_path / "two.csv", ["t", "pos_a", "pos_b", "eff_a"],
                       [log.t, log.q, log.tau[:, 0]])  # fmt: skip
    with pytest.raises(LogFormatError, match=r"no torque column for pos_b \(every joint needs "
                       r"pos_<joint> and eff_<joint>\)"):  # fmt: skip
        read_log(path, columns={"q_": "pos_", "tau_": "eff_"})


def test_two_file_columns_for_one_layout_column(tmp_path):
    log = reference()
    path = write_table(
        tmp_path / "log.csv",
        ["t", "pos_shoulder", "pos_elbow", "Elbow", "tau_shoulder", "tau_elbow"],
        [log.t, log.q, log.q[:, 1], log.tau],
    )
    with pytest.raises(JointMismatchError, match=r"duplicated columns: q_elbow \(columns 3, 4\)"):
        read_log(path, columns={"q_": "pos_", "q_elbow": "Elbow"})


def test_column_archives_take_the_same_mapping(tmp_path):
    log = reference()
    path = tmp_path / "cols.npz"
    arrays = {"stamp": log.t}
    arrays |= {f"pos_{j}": log.q[:, i] for i, j in enumerate(JOINTS)}
    arrays |= {f"eff_{j}": log.tau[:, i] for i, j in enumerate(JOINTS)}
    np.savez(path, **arrays)
    back = read_log(path, columns={"time": "stamp", "q_": "pos_", "tau_": "eff_"})
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)
    np.testing.assert_array_equal(back.t, log.t)


def test_a_commented_header_with_a_mapped_time_column(tmp_path):
    log = reference(k=5)
    path = write_table(tmp_path / "log.csv", ["# stamp", "pos_a", "eff_a"],
                       [log.t, log.q[:, 0], log.tau[:, 0]])  # fmt: skip
    back = read_log(path, columns={"time": "stamp", "q_": "pos_", "tau_": "eff_"})
    np.testing.assert_array_equal(back.t, log.t)
