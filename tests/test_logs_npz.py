"""NPZ logs: both layouts, and the archives dynid refuses."""

import hashlib
import zipfile

import numpy as np
import pytest

from dynid.exceptions import JointMismatchError, LogFormatError
from dynid.logs import Log, read_log
from dynid.logs.formats.npz import write_npz

JOINTS = ("shoulder", "elbow", "wrist")


def random_log(seed=0, k=50, truth=True):
    rng = np.random.default_rng(seed)
    extra = {}
    if truth:
        extra = {name: rng.normal(size=(k, 3)) for name in ("dq", "ddq", "q_true", "tau_true")}
    return Log(
        t=np.cumsum(rng.uniform(0.5e-3, 1.5e-3, k)),
        joint_names=JOINTS,
        q=rng.normal(size=(k, 3)),
        tau=rng.normal(scale=30, size=(k, 3)),
        **extra,
    )


def digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.mark.parametrize("seed", range(3))
def test_matrix_layout_round_trip_is_exact(tmp_path, seed):
    log = random_log(seed)
    path = write_npz(log, tmp_path / "log.npz")
    back = read_log(path)
    assert back.joint_names == JOINTS and back.meta["format"] == "npz"
    for name in ("t", "q", "tau", "dq", "ddq", "q_true", "tau_true"):
        np.testing.assert_array_equal(getattr(back, name), getattr(log, name))


def test_column_layout_reads_like_csv(tmp_path):
    log = random_log(5, truth=False)
    columns = {"t": log.t, "comment_free_extra": np.zeros(log.n_samples)}
    for i, j in enumerate(JOINTS):
        columns[f"tau_{j}"] = log.tau[:, i]
        columns[f"q_{j}"] = log.q[:, i]
    path = tmp_path / "columns.npz"
    np.savez(path, **columns)
    back = read_log(path)
    np.testing.assert_array_equal(back.q, log.q)
    np.testing.assert_array_equal(back.tau, log.tau)
    assert back.meta["ignored_columns"] == ["comment_free_extra"]


def test_misnamed_npz_is_read_by_content(tmp_path):
    path = write_npz(random_log(1), tmp_path / "log.npz")
    other = tmp_path / "log.csv"
    other.write_bytes(path.read_bytes())
    assert read_log(other).meta["format"] == "npz"


def _save(path, **arrays):
    with open(path, "wb") as fh:
        np.savez(fh, **arrays)
    return path


def test_bad_archives(tmp_path):
    t = np.arange(4) * 0.01
    q = np.zeros((4, 2))
    names = np.array(["a", "b"])
    cases = {
        "missing_tau": (dict(t=t, joint_names=names, q=q), "no array 'tau'"),
        "missing_names": (dict(t=t, q=q, tau=q), "no array 'joint_names'"),
        "bad_shape": (dict(t=t, joint_names=names, q=q, tau=np.zeros((3, 2))), "has shape"),
        "text_array": (dict(t=t, joint_names=names, q=q, tau=np.full((4, 2), "x")), "not numbers"),
        "object": (
            dict(t=t, joint_names=names, q=q, tau=np.array([None] * 8).reshape(4, 2)),
            "pickle",
        ),
        "nan": (
            dict(t=t, joint_names=names, q=q, tau=np.where(np.eye(4, 2) > 0, np.nan, 0)),
            r"sample 0, column tau\[a\]: NaN",
        ),
        "backwards": (dict(t=t[::-1], joint_names=names, q=q, tau=q), "time goes backwards"),
        "columns_no_tau": (dict(t=t, q_a=t), "no torque columns"),
        "columns_ragged": (dict(t=t, q_a=t, tau_a=t[:3]), "same length"),
        "empty": ({}, "empty NPZ archive"),
    }
    for name, (arrays, pattern) in cases.items():
        if name == "object":
            path = tmp_path / f"{name}.npz"
            with open(path, "wb") as fh:
                np.savez(fh, allow_pickle=True, **arrays)
        else:
            path = _save(tmp_path / f"{name}.npz", **arrays)
        before = digest(path)
        with pytest.raises(LogFormatError, match=pattern) as info:
            read_log(path)
        assert str(info.value).startswith(str(path)), name
        assert digest(path) == before


def test_duplicated_joint_names_in_matrix_layout(tmp_path):
    t = np.arange(3.0)
    path = _save(
        tmp_path / "dup.npz",
        t=t,
        joint_names=np.array(["a", "a"]),
        q=np.zeros((3, 2)),
        tau=np.zeros((3, 2)),
    )
    with pytest.raises(JointMismatchError, match="duplicated joints a"):
        read_log(path)


def test_truncated_and_garbage_archives(tmp_path):
    good = write_npz(random_log(2), tmp_path / "good.npz").read_bytes()
    truncated = tmp_path / "truncated.npz"
    truncated.write_bytes(good[: len(good) // 2])
    with pytest.raises(LogFormatError, match="NPZ archive") as info:
        read_log(truncated)
    assert str(info.value).startswith(str(truncated))
    garbage = tmp_path / "garbage.npz"
    garbage.write_bytes(b"PK\x03\x04" + bytes(range(256)) * 4)
    with pytest.raises(LogFormatError, match="NPZ archive"):
        read_log(garbage)
    npy = tmp_path / "array.npz"
    with open(npy, "wb") as fh:
        np.save(fh, np.zeros(3))
    with pytest.raises(LogFormatError, match=r"single \.npy array"):
        read_log(npy)
    assert zipfile.is_zipfile(tmp_path / "good.npz")


def test_byte_string_joint_names(tmp_path):
    t = np.arange(3.0)
    names = np.array([b"a", b"b"])
    path = _save(
        tmp_path / "b.npz", t=t, joint_names=names, q=np.zeros((3, 2)), tau=np.zeros((3, 2))
    )
    assert read_log(path).joint_names == ("a", "b")
