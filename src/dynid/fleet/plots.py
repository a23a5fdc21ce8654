"""A figure per robot: its joint terms (armature, friction, offsets) over the identification dates.

One panel per joint term, the estimates ± 2σ against the date; the later point of a flagged
change (:mod:`dynid.fleet.drift`) is drawn in red. Figures are built without pyplot (Agg-safe,
:mod:`dynid.plots._figure`) and written atomically.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Sequence
from pathlib import Path

from dynid.fleet.drift import Drift, is_joint_term
from dynid.fleet.item import ItemRecord, parameter_order

__all__ = ["plot_robot_drift", "write_drift_plots"]

_COLUMNS = 3


def plot_robot_drift(
    robot: str,
    records: Sequence[ItemRecord],
    drifts: Sequence[Drift],
    path: str | os.PathLike[str],
) -> Path | None:
    """Write the joint-term figure of ``robot`` to ``path``; None if it has no joint term.

    Args:
        robot: the robot.
        records: the fleet's records (others' and failed ones are skipped).
        drifts: the comparisons of :func:`~dynid.fleet.drift.detect_drift` (for the flags).
        path: the image file (``.png``, ``.svg`` or ``.pdf``).
    """
    from dynid.plots._figure import new_figure, save_figure

    mine = [r for r in records if r.robot == robot and r.status == "ok"]
    names = [n for n in parameter_order(mine) if is_joint_term(n)]
    if not names:
        return None
    flagged = {(d.parameter, d.date_to) for d in drifts if d.robot == robot and d.flagged}
    rows = math.ceil(len(names) / _COLUMNS)
    fig = new_figure(4.0 * min(len(names), _COLUMNS), 2.4 * rows + 0.6)
    fig.suptitle(f"{robot}: joint terms over time (±2σ; red: change beyond the drift threshold)")
    axes = fig.subplots(rows, _COLUMNS, squeeze=False, sharex=True)
    for k, name in enumerate(names):
        ax = axes[k // _COLUMNS][k % _COLUMNS]
        points = sorted(
            (
                _dt.datetime.fromisoformat(r.date),
                r.theta[r.names.index(name)],
                r.std[r.names.index(name)],
                r.date,
            )
            for r in mine
            if name in r.names
        )
        dates = [p[0] for p in points]
        values = [p[1] for p in points]
        errors = [2 * p[2] if math.isfinite(p[2]) else 0.0 for p in points]
        ax.errorbar(dates, values, yerr=errors, fmt="o-", ms=4, capsize=3, color="tab:blue")
        bad = [p for p in points if (name, p[3]) in flagged]
        if bad:
            ax.plot([p[0] for p in bad], [p[1] for p in bad], "o", color="tab:red", ms=7)
        unit = next((r.units[r.names.index(name)] for r in mine if name in r.names), "")
        ax.set_title(f"{name} [{unit}]" if unit else name, fontsize=9)
        ax.tick_params(labelsize=7)
        for label in ax.get_xticklabels():
            label.set_rotation(30)
    for k in range(len(names), rows * _COLUMNS):
        axes[k // _COLUMNS][k % _COLUMNS].set_visible(False)
    return save_figure(fig, path)


def write_drift_plots(
    records: Sequence[ItemRecord], drifts: Sequence[Drift], directory: str | os.PathLike[str]
) -> list[Path]:
    """Write ``DIRECTORY/drift_<robot>.png`` for every robot with joint terms; the paths."""
    out = []
    for robot in dict.fromkeys(r.robot for r in records):
        safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in robot)
        written = plot_robot_drift(robot, records, drifts, Path(directory) / f"drift_{safe}.png")
        if written is not None:
            out.append(written)
    return out
