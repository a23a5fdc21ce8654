"""Log readers (first version: CSV and NPZ without timing repair; see issue 5 for the full set)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from dynid.exceptions import LogFormatError
from dynid.logs.base import Log
from dynid.logs.io import _FIELDS, CSV_PREFIXES

__all__ = ["read"]


def read(path: str | os.PathLike[str]) -> Log:
    """Read a ``.csv`` or ``.npz`` log."""
    path = Path(path)
    if not path.is_file():
        raise LogFormatError(f"{path}: no such file", file=str(path))
    if path.suffix.lower() == ".npz":
        with np.load(path, allow_pickle=False) as data:
            fields = {name: data[name] for name in _FIELDS if name in data}
            return Log(
                t=data["t"],
                joint_names=tuple(data["joint_names"].tolist()),
                source=str(path),
                **fields,
            )
    with open(path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    values = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    joints = [h[2:] for h in header if h.startswith("q_")]
    fields = {}
    for name, prefix in CSV_PREFIXES.items():
        cols = [header.index(prefix + j) for j in joints if prefix + j in header]
        if len(cols) == len(joints):
            fields[name] = values[:, cols]
    if "tau" not in fields:
        raise LogFormatError(f"{path}: tau_<joint> columns missing", file=str(path))
    return Log(
        t=values[:, header.index("t")], joint_names=tuple(joints), source=str(path), **fields
    )
