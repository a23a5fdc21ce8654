"""read_log / write_log dispatch: by content first, then suffix; refusals name the file."""

import numpy as np
import pytest

from dynid.exceptions import LogFormatError
from dynid.logs import Log, detect_format, read_log, write_log


def small_log():
    t = np.arange(20) * 1e-3
    q = np.c_[np.sin(t), np.cos(t)]
    return Log(t=t, joint_names=("a", "b"), q=q, tau=2 * q)


@pytest.mark.parametrize(
    ("name", "kind"),
    [("x.csv", "csv"), ("x.npz", "npz"), ("x.bag", "rosbag1"), ("x.mcap", "rosbag2")],
)
def test_write_log_by_suffix_and_read_back_by_content(tmp_path, name, kind):
    log = small_log()
    path = write_log(log, tmp_path / name)
    assert detect_format(path) == kind
    back = read_log(path)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)
    np.testing.assert_allclose(back.t, log.t, atol=1e-12)


def test_unknown_suffix_and_missing_paths(tmp_path):
    with pytest.raises(LogFormatError, match=r"unknown log format '\.xlsx'"):
        write_log(small_log(), tmp_path / "x.xlsx")
    with pytest.raises(LogFormatError, match="no such file") as info:
        read_log(tmp_path / "nothing.csv")
    assert str(info.value).startswith(str(tmp_path / "nothing.csv"))


def test_text_with_any_suffix_is_csv(tmp_path):
    path = tmp_path / "log.data"
    path.write_text("t;q_a;tau_a\n0;1;2\n0.001;1;2\n")
    assert detect_format(path) == "csv"
    assert read_log(path).meta["delimiter"] == "semicolon"


def test_write_is_atomic_and_leaves_no_temporary_files(tmp_path):
    write_log(small_log(), tmp_path / "a.csv")
    write_log(small_log(), tmp_path / "a.npz")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.npz"]


def test_an_unpickled_log_is_aligned_even_from_unaligned_buffers():
    # Dask sends large arrays as out-of-band pickle buffers and may deliver them at odd
    # addresses; scipy's compiled routines (splines of the automatic filter choice) refuse
    # unaligned arrays. An unpickled Log goes through its constructor, which aligns them.
    import pickle

    import scipy.interpolate

    from dynid.logs import Log

    t = np.arange(2000) * 1e-3
    log = Log(t=t, joint_names=("a",), q=np.sin(t)[:, None], tau=np.cos(t)[:, None])
    buffers: list[pickle.PickleBuffer] = []
    data = pickle.dumps(log, protocol=5, buffer_callback=buffers.append)
    shifted = []
    for b in buffers:
        raw = bytearray(b.raw().nbytes + 3)
        raw[3:] = b.raw()
        shifted.append(memoryview(raw)[3:])
    back = pickle.loads(data, buffers=shifted)
    assert all(a.flags.aligned for a in (back.t, back.q, back.tau))
    np.testing.assert_array_equal(back.q, log.q)
    spline = scipy.interpolate.make_interp_spline(back.t[::100], back.q[::100, 0], k=5)
    assert np.max(np.abs(spline(back.t) - np.sin(t))) < 1e-6
