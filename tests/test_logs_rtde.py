"""UR RTDE records (the CSV files of UR's RTDE recorders) read as logs: fields, joints, currents.

The samples are written here in the layout of the recorders: a ``timestamp`` column and
``<field>_<i>`` for every value of a vector field (``actual_q_0`` … ``actual_q_5``), space- or
comma-separated, with the other fields a recipe records (target positions, TCP pose, modes).
"""

import numpy as np
import pytest

from dynid.exceptions import LogFormatError
from dynid.logs import ReaderOptions, prepare_logs, read_log

UR_JOINTS = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
FIELDS = (
    "target_q",
    "actual_q",
    "actual_qd",
    "actual_current",
    "target_current",
    "target_moment",
    "actual_TCP_pose",
)


def record(path, delimiter=" ", k=400, fields=FIELDS, seed=0):
    """An RTDE record of ``k`` cycles at 500 Hz; returns the values of every field."""
    rng = np.random.default_rng(seed)
    t = 8123.456 + 0.002 * np.arange(k)  # controller time [s]
    w = np.arange(1, 7) * 0.7
    q = 0.5 * np.sin(np.outer(t - t[0], w))
    values = {
        "target_q": q + 1e-4,
        "actual_q": q,
        "actual_qd": 0.5 * w * np.cos(np.outer(t - t[0], w)),
        "actual_current": rng.normal(size=(k, 6)),
        "target_current": rng.normal(size=(k, 6)),
        "target_moment": rng.normal(scale=20, size=(k, 6)),
        "actual_TCP_pose": rng.normal(size=(k, 6)),
    }
    header = ["timestamp"] + [f"{f}_{i}" for f in fields for i in range(6)] + ["robot_mode"]
    rows = np.column_stack([t, *(values[f] for f in fields), np.full(k, 7.0)])
    lines = [delimiter.join(header)] + [delimiter.join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    return t, values


@pytest.mark.parametrize("delimiter", [" ", ","])
def test_a_record_is_a_log_of_motor_currents_with_numbered_joints(tmp_path, delimiter):
    path = tmp_path / "robot_data.csv"
    t, values = record(path, delimiter)
    log = read_log(path)
    assert log.meta["format"] == "rtde"
    assert log.joint_names == tuple(str(i) for i in range(6))
    np.testing.assert_array_equal(log.t, t)
    np.testing.assert_array_equal(log.q, values["actual_q"])
    np.testing.assert_array_equal(log.dq, values["actual_qd"])
    np.testing.assert_array_equal(log.current, values["actual_current"])
    assert log.tau is None
    # The other fields are ignored, and said to be.
    assert "target_q_0" in log.meta["ignored_columns"]
    assert "target_moment_5" in log.meta["ignored_columns"]
    # The same numbers as numpy reads from the file.
    table = np.loadtxt(path, delimiter=None if delimiter == " " else delimiter, skiprows=1)
    np.testing.assert_array_equal(log.q, table[:, 7:13])


def test_numbered_joints_are_the_models_in_order_and_currents_become_torques(tmp_path):
    path = tmp_path / "robot_data.csv"
    _, values = record(path)
    gains = dict(zip(UR_JOINTS, [10.0, 11.0, 9.5, 4.0, 4.1, 4.2], strict=True))
    prepared = prepare_logs(read_log(path), UR_JOINTS, drive_gains=gains)
    (segment,) = prepared.segments
    assert segment.joint_names == UR_JOINTS
    np.testing.assert_array_equal(segment.q, values["actual_q"])
    np.testing.assert_allclose(
        segment.tau, values["actual_current"] * np.array(list(gains.values())), rtol=1e-15
    )
    assert any("numbered joints taken in the model's order (0=shoulder_pan_joint" in n
               for n in prepared.notes)  # fmt: skip


def test_target_moment_is_the_torque_only_when_asked(tmp_path):
    path = tmp_path / "robot_data.csv"
    _, values = record(path)
    log = read_log(path, ReaderOptions(effort="torque"))
    np.testing.assert_array_equal(log.tau, values["target_moment"])
    np.testing.assert_array_equal(log.current, values["actual_current"])
    assert any("target_moment" in n and "not measured" in n for n in log.meta["notes"])
    prepared = prepare_logs(log, UR_JOINTS)
    np.testing.assert_array_equal(prepared.segments[0].tau, values["target_moment"])


def test_records_without_the_fields_they_need(tmp_path):
    path = tmp_path / "q_only.csv"
    record(path, fields=("actual_q", "target_moment"))
    with pytest.raises(LogFormatError) as info:
        read_log(path)
    message = str(info.value)
    assert message.startswith(f"{path}: UR RTDE record without actual_current_<i> columns")
    assert "record actual_current" in message and "effort='torque'" in message
    # No velocities recorded: the log has none; target_moment still reads as the torque.
    log = read_log(path, effort="torque")
    assert log.dq is None and log.current is None and log.tau.shape == (400, 6)
    path = tmp_path / "no_moment.csv"
    record(path, fields=("actual_q", "actual_current"))
    with pytest.raises(LogFormatError, match="without target_moment_<i> columns; record"):
        read_log(path, effort="torque")


def test_a_bad_cell_of_a_record_names_its_line_and_field(tmp_path):
    path = tmp_path / "robot_data.csv"
    record(path, k=20)
    lines = path.read_text().splitlines()
    cells = lines[5].split(" ")
    cells[8] = "nan"  # actual_q_1
    lines[5] = " ".join(cells)
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match=r"line 6, column actual_q_1: NaN"):
        read_log(path)
