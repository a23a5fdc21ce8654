r"""Drift per robot: parameter changes between consecutive identifications, in standard errors.

For each robot, its accepted identifications (status ``ok``) are ordered by date (ties in
manifest order). For every parameter two consecutive ones share, the change is scored by

.. math:: z = \frac{|\hat\theta_{k+1} - \hat\theta_k|}{\sqrt{\sigma_k^2 + \sigma_{k+1}^2}},

σ the standard errors of the two estimates, and flagged when z > K (``--drift-sigma``, default 3).

By default only the joint terms (armature, friction, offsets:
:data:`dynid.dynamics.terms.SUFFIX`) are compared: they are what wear changes. The standard
inertial parameters of the consistent method are held by the prior where a trajectory does
not excite them, so two trajectories of the same arm moved some by up to 21 σ (6 s UR5 logs);
``parameters="all"`` compares them too (for a payload change, say). Parameters with an infinite
or zero σ are never scored.

How far the σ can be trusted: the engine's standard errors count the residuals' lag-1
correlation (:mod:`dynid.identification.correlation`); σ that treat the samples as independent
would be too small. On the 8 simulated 20 s UR5 logs of ``benchmarks/fleet.py`` (two arms,
default options, automatic filter and joint terms), 1 of 55 unchanged joint-term comparisons
passed 3 σ (3.1 σ) and friction raised by half put 9 of 11 terms above it (up to 71 σ). K = 3 is
a screening threshold.
"""

from __future__ import annotations

import csv
import datetime as _dt
import itertools
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from dynid._util.io import atomic_path
from dynid.dynamics.terms import SUFFIX
from dynid.fleet.item import ItemRecord

__all__ = [
    "DEFAULT_SIGMA",
    "DRIFT_COLUMNS",
    "Drift",
    "detect_drift",
    "is_joint_term",
    "write_drift",
]

DEFAULT_SIGMA = 3.0
DRIFT_COLUMNS = (
    "robot",
    "parameter",
    "date_from",
    "date_to",
    "value_from",
    "value_to",
    "std_from",
    "std_to",
    "change",
    "z",
    "flagged",
)


def is_joint_term(name: str) -> bool:
    """Whether ``name`` (``<joint>.<tag>``) is a joint term rather than a body parameter."""
    return "." in name and name.rsplit(".", 1)[1] in SUFFIX.values()


@dataclass(frozen=True)
class Drift:
    """One parameter of one robot between two consecutive identifications.

    Attributes:
        robot: the robot.
        parameter: the parameter's name.
        date_from: date of the earlier identification (ISO).
        date_to: date of the later one.
        value_from: the earlier estimate.
        value_to: the later estimate.
        std_from: its standard error.
        std_to: the later one's.
        change: ``value_to - value_from``.
        z: ``|change| / sqrt(std_from² + std_to²)``.
        flagged: ``z > K``.
    """

    robot: str
    parameter: str
    date_from: str
    date_to: str
    value_from: float
    value_to: float
    std_from: float
    std_to: float
    change: float
    z: float
    flagged: bool


def _order(record: ItemRecord, index: int) -> tuple[_dt.datetime, int]:
    return _dt.datetime.fromisoformat(record.date), index


def detect_drift(
    records: Sequence[ItemRecord], sigma: float = DEFAULT_SIGMA, parameters: str = "joint"
) -> list[Drift]:
    """Every consecutive comparison of every scored parameter (see the module).

    Args:
        records: the items, in manifest order (error and refused items are skipped).
        sigma: K: a change of more than K combined standard errors is flagged.
        parameters: ``"joint"`` (joint terms only) or ``"all"``.

    Returns:
        The comparisons, by robot (first appearance), date, then parameter order.
    """
    if parameters not in ("joint", "all"):
        raise ValueError(f"parameters must be 'joint' or 'all', not {parameters!r}")
    by_robot: dict[str, list[tuple[tuple[_dt.datetime, int], ItemRecord]]] = {}
    for index, record in enumerate(records):
        if record.status == "ok":
            by_robot.setdefault(record.robot, []).append((_order(record, index), record))
    out: list[Drift] = []
    for robot, items in by_robot.items():
        ordered = [r for _, r in sorted(items, key=lambda x: x[0])]
        for before, after in itertools.pairwise(ordered):
            later = {n: (v, s) for n, v, s in zip(after.names, after.theta, after.std, strict=True)}
            for name, value, std in zip(before.names, before.theta, before.std, strict=True):
                if name not in later or (parameters == "joint" and not is_joint_term(name)):
                    continue
                value_to, std_to = later[name]
                scale = math.hypot(std, std_to)
                if not (math.isfinite(scale) and scale > 0):
                    continue
                change = value_to - value
                z = abs(change) / scale
                out.append(
                    Drift(
                        robot=robot,
                        parameter=name,
                        date_from=before.date,
                        date_to=after.date,
                        value_from=value,
                        value_to=value_to,
                        std_from=std,
                        std_to=std_to,
                        change=change,
                        z=z,
                        flagged=z > sigma,
                    )
                )
    return out


def write_drift(drifts: Sequence[Drift], directory: str | os.PathLike[str]) -> Path:
    """Write ``DIRECTORY/drift.csv`` (every comparison, a ``flagged`` column), atomically."""
    path = Path(directory) / "drift.csv"
    with atomic_path(path) as tmp, tmp.open("w", newline="") as handle:
        writer = csv.writer(handle)
        writer.writerow(DRIFT_COLUMNS)
        for d in drifts:
            writer.writerow(
                [
                    d.robot,
                    d.parameter,
                    d.date_from,
                    d.date_to,
                    repr(d.value_from),
                    repr(d.value_to),
                    repr(d.std_from),
                    repr(d.std_to),
                    repr(d.change),
                    repr(d.z),
                    d.flagged,
                ]
            )
    return path
