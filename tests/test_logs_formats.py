"""The table of log formats and the reader options: dispatch, detection, optional packages."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from dynid.exceptions import InputError, LogFormatError, MissingDependencyError
from dynid.logs import Log, ReaderOptions, detect_format, read_log, write_log
from dynid.logs import formats as formats_module
from dynid.logs.formats import FORMATS, LogFormat, detect, for_suffix, get
from dynid.logs.formats import csv as csv_module
from dynid.logs.options import parse_columns


def small_log(k=30):
    t = np.arange(k) * 1e-3
    q = np.c_[np.sin(t), np.cos(t)]
    return Log(t=t, joint_names=("a", "b"), q=q, tau=2 * q, dq=np.c_[np.cos(t), -np.sin(t)])


def test_every_format_is_declared_once_and_every_writer_reads_back(tmp_path):
    names = [f.name for f in FORMATS]
    assert len(set(names)) == len(names)
    assert FORMATS[-1].name == "csv"  # takes any file: tried last
    fields = set(ReaderOptions.__dataclass_fields__)
    log = small_log()
    for fmt in FORMATS:
        assert set(fmt.options) <= fields, fmt.name
        assert fmt.magic or fmt.sniff is not None, fmt.name
        for suffix in fmt.suffixes if fmt.write is not None else ():
            assert for_suffix(Path("x" + suffix.upper())) is fmt
            path = write_log(log, tmp_path / f"log_{fmt.name}{suffix}")
            assert detect(path) is fmt and detect_format(path) == fmt.name
            back = read_log(path)
            assert back.meta["format"] == fmt.name
            np.testing.assert_array_equal(back.q, log.q)
            np.testing.assert_array_equal(back.tau, log.tau)
            np.testing.assert_array_equal(back.dq, log.dq)
    assert get("rtde").write is None
    with pytest.raises(LogFormatError, match="unknown log format 'xlsx'; formats: npz, "):
        get("xlsx")


def test_a_new_format_is_one_module_and_one_line(tmp_path, monkeypatch):
    """A format added to the table is detected, read and written with no other change."""

    def read(path, options):
        t, q, tau = np.loadtxt(path, skiprows=1, unpack=True, ndmin=2)
        return Log(t=t, joint_names=(options.joints or ("j",))[:1], q=q, tau=tau,
                   meta={"format": "mine"})  # fmt: skip

    def write(log, path):
        rows = np.c_[log.t, log.q[:, 0], log.tau[:, 0]]
        np.savetxt(path, rows, header="MINE", comments="")
        return path

    def sniff(path, head):
        return head.startswith(b"MINE\n")

    mine = LogFormat("mine", "test format", read, write, (".mine",), sniff=sniff)
    monkeypatch.setattr(formats_module, "FORMATS", (mine, *FORMATS))
    log = Log(t=np.arange(5) * 1e-3, joint_names=("j",), q=np.arange(5.0), tau=np.ones(5))
    path = write_log(log, tmp_path / "x.mine")
    assert detect_format(path) == "mine"
    back = read_log(path, joints=("elbow",))
    assert back.joint_names == ("elbow",)
    np.testing.assert_array_equal(back.q, log.q)


def test_reader_options_are_checked_and_read_log_takes_changes_as_keywords(tmp_path):
    assert ReaderOptions().effort is None and ReaderOptions().topic == "/joint_states"
    with pytest.raises(LogFormatError, match="effort must be 'torque' or 'current', not 'amps'"):
        ReaderOptions(effort="amps")
    with pytest.raises(LogFormatError, match="stamps must be 'auto', 'header' or 'bag'"):
        ReaderOptions(stamps="wall")
    with pytest.raises(InputError, match=r"unknown reader option 'topik'; ReaderOptions has topic"):
        read_log(write_log(small_log(), tmp_path / "a.csv"), topik="/x")
    options = ReaderOptions(joints=["a", "b"], columns={"t": "stamp"})
    assert options.joints == ("a", "b") and options.columns == {"time": "stamp"}
    assert options.updated(topic=None).topic is None and options.updated() is options
    assert ReaderOptions().effort_or("current").effort == "current"
    assert ReaderOptions(effort="torque").effort_or("current").effort == "torque"
    assert hash(options) == hash(ReaderOptions(joints=("a", "b"), columns={"time": "stamp"}))
    assert options == ReaderOptions(joints=("a", "b"), columns={"time": "stamp"})


@pytest.mark.parametrize(
    ("columns", "message"),
    [
        ({"pos_": "q_"}, r"'pos_' is not a column of the log layout; use time, a prefix"),
        ({"q_": " "}, "q_ maps to an empty name"),
        ({"q_": "x_", "tau_": "x_"}, "q_ and tau_ both map to 'x_'"),
    ],
)
def test_column_mappings_that_cannot_be_meant_are_refused(columns, message):
    with pytest.raises(InputError, match=message):
        ReaderOptions(columns=columns)


def test_parse_columns_reads_the_command_line_form():
    assert parse_columns("time=stamp, q_=pos_") == {"time": "stamp", "q_": "pos_"}
    assert parse_columns(["q_=pos_", "tau_elbow=Torque 2"]) == {
        "q_": "pos_",
        "tau_elbow": "Torque 2",
    }
    with pytest.raises(InputError, match="columns: 'q_' is not NAME=VALUE"):
        parse_columns("q_")
    with pytest.raises(InputError, match="columns: q_ is mapped twice"):
        parse_columns("q_=a,q_=b")


def test_the_cli_builds_the_reader_options():
    from dynid.cli import build_parser
    from dynid.cli.options import reader_options

    argv = ["identify", "--urdf", "arm4", "log.csv", "--out", "x.urdf", "--effort", "current"]
    argv += ["--columns", "time=stamp,q_=pos_", "--columns", "tau_=eff_", "--topic", "/arm/js"]
    args = build_parser("identify").parse_args(argv)
    assert reader_options(args) == ReaderOptions(
        topic="/arm/js", effort="current", columns={"time": "stamp", "q_": "pos_", "tau_": "eff_"}
    )
    argv = ["gains", "--urdf", "ur5", "--unloaded", "a.csv", "--loaded", "b.csv"]
    args = build_parser("gains").parse_args([*argv, "--payload-mass", "1", "--link", "tool0"])
    assert reader_options(args) == ReaderOptions(effort="current")
    for command in ("plot", "view", "payload"):
        parser = build_parser(command)
        flags = {s for a in parser._subparsers._group_actions[0].choices[command]._actions
                 for s in a.option_strings}  # fmt: skip
        assert {"--topic", "--effort", "--columns"} <= flags, command


def test_a_bag_without_rosbags_names_the_extra_and_csv_needs_neither_extra(tmp_path, monkeypatch):
    bag = write_log(small_log(), tmp_path / "log.bag")
    csv = write_log(small_log(), tmp_path / "log.csv")
    for name in ("rosbags", "rosbags.highlevel", "rosbags.typesys", "pyarrow", "pyarrow.csv"):
        monkeypatch.setitem(sys.modules, name, None)  # import of it raises ImportError
    with pytest.raises(MissingDependencyError) as info:
        read_log(bag)
    assert str(info.value) == f'{bag}: ROS bags need rosbags: pip install "dynid[ros]"'
    assert "\n" not in str(info.value)
    with pytest.raises(MissingDependencyError, match=r'pip install "dynid\[ros\]"'):
        write_log(small_log(), tmp_path / "new.mcap")
    np.testing.assert_array_equal(read_log(csv).q, small_log().q)
    # A large file without pyarrow: parsed line by line, and the notes say what would help.
    monkeypatch.setattr(csv_module, "FAST_PARSE_BYTES", 0)
    slow = read_log(csv)
    np.testing.assert_array_equal(slow.q, small_log().q)
    assert any('pip install "dynid[fast-csv]"' in note for note in slow.meta["notes"])


def test_importing_the_logs_package_imports_no_optional_package():
    code = (
        "import sys, dynid.logs, dynid.logs.formats\n"
        "print(sorted(m for m in ('rosbags', 'pyarrow') if m in sys.modules))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_detection_reads_the_content_not_the_suffix(tmp_path):
    npz = write_log(small_log(), tmp_path / "log.npz")
    renamed = npz.rename(tmp_path / "log.csv")
    assert detect_format(renamed) == "npz"
    rtde = tmp_path / "record.txt"
    rtde.write_text("timestamp actual_q_0 actual_current_0\n1.0 0.1 0.5\n1.002 0.2 0.6\n")
    assert detect_format(rtde) == "rtde"
    with pytest.raises(LogFormatError, match="no such file"):
        detect_format(tmp_path / "absent.csv")
