"""CSV logs: the DESIGN.md layout, delimiters, tolerated variations, and every bad-input case."""

import hashlib

import numpy as np
import pytest

from dynid.exceptions import DynidError, JointMismatchError, LogFormatError
from dynid.logs import Log, read_log, write_log
from dynid.logs.formats.csv import read_csv, write_csv

JOINTS = ("shoulder", "elbow", "wrist")


def random_log(seed=0, k=50, truth=True):
    rng = np.random.default_rng(seed)
    n = len(JOINTS)
    extra = {}
    if truth:
        extra = {name: rng.normal(size=(k, n)) for name in ("dq", "ddq", "q_true", "tau_true")}
    return Log(
        t=np.cumsum(rng.uniform(0.5e-3, 1.5e-3, k)),
        joint_names=JOINTS,
        q=rng.normal(size=(k, n)),
        tau=rng.normal(scale=30, size=(k, n)),
        **extra,
    )


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("seed", range(3))
def test_write_then_read_is_exact_for_every_signal(tmp_path, seed):
    log = random_log(seed)
    path = write_csv(log, tmp_path / "log.csv")
    back = read_log(path)
    assert back.joint_names == JOINTS
    for name in ("t", "q", "tau", "dq", "ddq", "q_true", "tau_true"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))
    assert back.meta["format"] == "csv" and back.source == str(path)


def _table(log, delimiter, decimal_comma=False):
    header = ["t"] + [f"{p}_{j}" for p in ("q", "tau") for j in JOINTS]
    rows = np.hstack([log.t[:, None], log.q, log.tau])
    fmt = "{:.17g}"
    lines = [delimiter.join(header)]
    for row in rows:
        cells = [fmt.format(v) for v in row]
        if decimal_comma:
            cells = [c.replace(".", ",") for c in cells]
        lines.append(delimiter.join(cells))
    return "\n".join(lines) + "\n"


@pytest.mark.parametrize(
    ("delimiter", "name"),
    [(",", "comma"), (";", "semicolon"), ("\t", "tab"), ("   ", "whitespace"), (" ", "whitespace")],
)
def test_delimiter_is_detected(tmp_path, delimiter, name):
    log = random_log(1, truth=False)
    path = tmp_path / "log.txt"
    path.write_text(_table(log, delimiter))
    back = read_log(path)
    assert back.meta["delimiter"] == name
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)


def test_semicolon_file_with_decimal_commas(tmp_path):
    log = random_log(2, truth=False)
    path = tmp_path / "excel.csv"
    path.write_text(_table(log, ";", decimal_comma=True))
    back = read_log(path)
    assert back.meta["decimal_comma"]
    np.testing.assert_array_equal(back.tau, log.tau)


def test_columns_in_any_order_with_units_quotes_comments_and_extra_text_columns(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text(
        "# exported by a robot controller\n"
        '"mode","tau_b [N·m]",q_a [rad],time,q_b,tau_a,current_a\n'
        "\n"
        "run,1.5,0.1,0.0,0.2,-3,7\n"
        "# a comment between rows\n"
        "run,1.6,0.11,0.001,0.21,-3.1,7\n"
        "\n"
    )
    back = read_log(path)
    assert back.joint_names == ("a", "b")
    np.testing.assert_array_equal(back.t, [0.0, 0.001])
    np.testing.assert_array_equal(back.q, [[0.1, 0.2], [0.11, 0.21]])
    np.testing.assert_array_equal(back.tau, [[-3, 1.5], [-3.1, 1.6]])
    assert back.meta["ignored_columns"] == ["mode", "current_a"]


def test_numpy_savetxt_default_hash_header(tmp_path):
    path = tmp_path / "log.csv"
    data = np.array([[0.0, 1.0, 2.0], [0.01, 1.5, 2.5]])
    np.savetxt(path, data, delimiter=",", header="t,q_j,tau_j")
    assert path.read_text().startswith("# t,")
    back = read_log(path)
    np.testing.assert_array_equal(back.tau[:, 0], [2.0, 2.5])


def test_incomplete_optional_group_is_dropped_with_a_note(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("t,q_a,q_b,tau_a,tau_b,dq_a\n0,1,2,3,4,5\n1,1,2,3,4,5\n")
    back = read_log(path)
    assert back.dq is None
    assert any("dq_<joint>" in note and "none for b" in note for note in back.meta["notes"])


BAD_CASES = {
    "empty": (b"", LogFormatError, "empty file"),
    "blank": (b"  \n\n", LogFormatError, "empty file"),
    "binary": (
        bytes(np.random.default_rng(7).integers(0, 256, 4096, dtype=np.uint8)),
        LogFormatError,
        "binary",
    ),
    "text_in_number": (
        b"t,q_a,tau_a\n0,1,2\n0.001,1,abc\n",
        LogFormatError,
        r"line 3, column tau_a: 'abc' is not a number",
    ),
    "empty_value": (
        b"t,q_a,tau_a\n0,1,2\n0.001,,2\n",
        LogFormatError,
        r"line 3, column q_a: empty",
    ),
    "short_row": (b"t,q_a,tau_a\n0,1,2\n0.001,1\n", LogFormatError, r"line 3 has 2 fields"),
    "no_torque": (b"t,q_a,q_b\n0,1,2\n", LogFormatError, r"no torque columns tau_<joint>"),
    "no_position": (b"t,tau_a\n0,1\n", LogFormatError, r"no position columns q_<joint>"),
    "torque_missing_for_one": (
        b"t,q_a,q_b,tau_a\n0,1,2,3\n",
        LogFormatError,
        r"no torque column for q_b",
    ),
    "no_time": (b"q_a,tau_a\n1,2\n", LogFormatError, r"no time column"),
    "duplicated_joint_columns": (
        b"t,q_a,tau_a,q_a,tau_b,q_b,tau_b\n0,1,2,1,0,0,0\n",
        JointMismatchError,
        r"duplicated columns: q_a \(columns 2, 4\); tau_b \(columns 5, 7\); keep one of each",
    ),
    "duplicated_time_column": (
        b"t,q_a,tau_a,t\n0,1,2,0\n",
        LogFormatError,
        r"duplicated columns: t \(columns 1, 4\)",
    ),
    "nan": (b"t,q_a,tau_a\n0,1,2\n0.001,nan,2\n", LogFormatError, r"line 3, column q_a: NaN"),
    "inf": (b"t,q_a,tau_a\n0,1,2\n0.001,1,-inf\n", LogFormatError, r"line 3, column tau_a: -Inf"),
    "time_backwards": (
        b"t,q_a,tau_a\n0,1,2\n0.002,1,2\n0.001,1,2\n",
        LogFormatError,
        r"line 4, column t: time goes backwards",
    ),
    "time_duplicated": (
        b"t,q_a,tau_a\n0,1,2\n0.001,1,2\n0.001,1,2\n",
        LogFormatError,
        r"line 4, column t: time stamp 0.001 s repeats",
    ),
    "header_only": (b"t,q_a,tau_a\n", LogFormatError, "no data rows"),
    "no_header": (b"0,1,2\n0.001,1,2\n", LogFormatError, "no header came before it"),
}


@pytest.mark.parametrize("case", sorted(BAD_CASES))
def test_bad_input_is_one_line_error_naming_the_file_and_file_is_unchanged(tmp_path, case):
    content, error, pattern = BAD_CASES[case]
    path = tmp_path / f"{case}.csv"
    path.write_bytes(content)
    before = digest(path)
    with pytest.raises(error, match=pattern) as info:
        read_log(path)
    message = str(info.value)
    assert isinstance(info.value, DynidError) and isinstance(info.value, ValueError)
    assert message.startswith(str(path)) and "\n" not in message
    assert info.value.file == str(path)
    assert digest(path) == before


def test_error_attributes_name_row_and_column(tmp_path):
    path = tmp_path / "log.csv"
    path.write_text("t,q_a,tau_a\n0,1,2\n0.001,1,2\n0.002,x,2\n")
    with pytest.raises(LogFormatError) as info:
        read_csv(path)
    assert info.value.row == 2 and info.value.column == "q_a"


def test_missing_file(tmp_path):
    with pytest.raises(LogFormatError, match="no such file"):
        read_log(tmp_path / "absent.csv")


def test_good_file_is_not_modified(tmp_path):
    path = write_csv(random_log(4), tmp_path / "log.csv")
    before = digest(path)
    read_log(path)
    assert digest(path) == before


def test_latin1_text_and_trailing_delimiters_are_read(tmp_path):
    path = tmp_path / "export.csv"
    path.write_bytes("t;q_a;tau_a;temp [\xb0C];\n0;1;2;20;\n0,001;1;2;20;\n".encode("latin-1"))
    log = read_log(path)
    np.testing.assert_array_equal(log.t, [0.0, 0.001])
    assert log.meta["ignored_columns"] == ["temp", ""]


# --------------------------------------------------------------------------------------------
# The vectorised '%.17g' writer against Python's own formatting (correctly rounded, dtoa).


def _python_text(values):
    """What numpy.savetxt(fmt="%.17g", delimiter=",") writes: Python's '%' per row."""
    row = ",".join(["%.17g"] * values.shape[1]) + "\n"
    return "".join(row % tuple(r) for r in values.tolist()).encode()


def _hard_values():
    rng = np.random.default_rng(7)
    tens = np.array([float(f"1e{k}") for k in range(-323, 309)])
    twos = 2.0 ** np.arange(-1074, 1024)
    edges = np.concatenate([tens, twos])
    return np.concatenate(
        [
            # log-uniform over the whole double range, subnormals included, both signs
            10 ** rng.uniform(-325, 308.2, 60_000) * rng.choice([-1.0, 1.0], 60_000),
            edges,
            np.nextafter(edges, 0),
            np.nextafter(edges, np.inf),
            # 17-digit rounding ties and near-ties: odd multiples of powers of two
            np.array([k * 2.0**-j for k in range(1, 400, 2) for j in range(0, 70, 3)]),
            np.arange(-2000, 2000, dtype=float),
            np.arange(20_001) * 1e-3,  # time stamps
            np.round(rng.normal(size=5000) * 65536 / (2 * np.pi)) * (2 * np.pi / 65536),  # LSBs
            [0.0, -0.0, np.nan, np.inf, -np.inf, 5e-324, -1.7976931348623157e308, 1e16, 1e17],
            [0.1, 1 / 3, 2 / 3, 1e-4, 9.99999999999999955e-5, 123456789012345678.0, 1e22, 1e23],
        ]
    )


@pytest.mark.slow
@pytest.mark.parametrize("columns", [1, 7])
def test_vectorised_text_is_pythons_percent_17g(columns):
    from dynid.logs.formats.csv import format_rows

    values = _hard_values()
    values = values[: values.size - values.size % columns].reshape(-1, columns)
    assert format_rows(values) == _python_text(values)


def test_vectorised_text_reads_back_exactly():
    from dynid.logs.formats.csv import format_rows

    values = _hard_values()
    values = values[np.isfinite(values)]
    text = format_rows(values[:, None]).decode().split()
    np.testing.assert_array_equal(np.array([float(s) for s in text]), values)


def test_written_file_is_what_numpy_savetxt_writes(tmp_path):
    log = random_log(3, k=2000)
    log.q[0, 0], log.tau[1, 1], log.dq[2, 2] = 0.0, -0.0, 1e-300  # zero, signed zero, tiny
    path = write_csv(log, tmp_path / "log.csv")
    header = ["t"] + [
        f"{p}_{j}" for p in ("q", "tau", "dq", "ddq", "qtrue", "tautrue") for j in JOINTS
    ]
    rows = np.hstack([log.t[:, None], log.q, log.tau, log.dq, log.ddq, log.q_true, log.tau_true])
    ref = tmp_path / "ref.csv"
    np.savetxt(ref, rows, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
    assert path.read_bytes() == ref.read_bytes()


def test_large_files_parse_exactly_as_small_ones(tmp_path, monkeypatch):
    """The pyarrow path for big files gives the very numbers numpy's loadtxt gives."""
    from dynid.logs.formats import csv as csv_module

    rng = np.random.default_rng(0)
    t = np.arange(2000) * 1e-3
    q = rng.normal(size=(2000, 2)) * 10.0 ** rng.integers(-8, 3, size=(2000, 2))
    log = Log(t=t, joint_names=("a", "b"), q=q, tau=rng.normal(size=(2000, 2)))
    path = write_log(log, tmp_path / "big.csv")
    slow = read_log(path)
    monkeypatch.setattr(csv_module, "FAST_PARSE_BYTES", 0)
    fast = read_log(path)
    assert np.array_equal(fast.q, slow.q) and np.array_equal(fast.tau, slow.tau)
    assert np.array_equal(fast.q, q)
    # A bad cell still gets the line-by-line message naming it.
    lines = path.read_text().splitlines()
    lines[7] = lines[7].replace(lines[7].split(",")[1], "oops", 1)
    bad = tmp_path / "bad.csv"
    bad.write_text("\n".join(lines) + "\n")
    with pytest.raises(LogFormatError, match="line 8, column q_a"):
        read_log(bad)
