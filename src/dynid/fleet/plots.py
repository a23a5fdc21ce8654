"""A figure per robot: its joint terms (armature, friction, offsets) over the identification dates.

One panel per kind of term (``fv``, ``fc``, ``armature``, ...), a line per joint: the estimates
± 2σ against the date; the later point of a flagged change (:mod:`dynid.fleet.drift`) is drawn
in red. Figures are built without pyplot (Agg-safe, :mod:`dynid.plots._figure`) and written
atomically.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
from collections.abc import Sequence
from pathlib import Path

from dynid.fleet.drift import Drift, is_joint_term
from dynid.fleet.item import ItemRecord, parameter_order
from dynid.plots._figure import new_figure, save_figure

__all__ = ["plot_robot_drift", "write_drift_plots"]

_COLUMNS = 2
#: At most this many dates are labelled on the time axis.
_MAX_TICKS = 6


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
    mine = [r for r in records if r.robot == robot and r.status == "ok"]
    names = [n for n in parameter_order(mine) if is_joint_term(n)]
    if not names:
        return None
    flagged = {(d.parameter, d.date_to) for d in drifts if d.robot == robot and d.flagged}
    dates = sorted({_dt.datetime.fromisoformat(r.date) for r in mine})
    # Days as plain numbers with the dates as tick labels, and one panel per kind of term (a
    # line per joint): matplotlib's date locator, the constrained layout and a panel per
    # parameter made a UR5 figure take 5 s to draw.
    origin = dates[0]

    def day(d: _dt.datetime) -> float:
        return (d - origin).total_seconds() / 86400.0

    kinds = list(dict.fromkeys(n.rsplit(".", 1)[1] for n in names))
    columns = min(len(kinds), _COLUMNS)
    rows = math.ceil(len(kinds) / _COLUMNS)
    height = 2.6 * rows + 0.9
    fig = new_figure(4.6 * columns + 0.6, height)
    fig.set_layout_engine(None)
    fig.subplots_adjust(
        left=0.07, right=0.98, top=1 - 0.75 / height, bottom=0.9 / height, hspace=0.45, wspace=0.3
    )
    fig.suptitle(f"{robot}: joint terms over time (±2σ; red: change beyond the drift threshold)")
    axes = fig.subplots(rows, _COLUMNS, squeeze=False, sharex=True)
    for k, kind in enumerate(kinds):
        ax = axes[k // _COLUMNS][k % _COLUMNS]
        unit = ""
        for name in (n for n in names if n.rsplit(".", 1)[1] == kind):
            at = [(r, r.names.index(name)) for r in mine if name in r.names]
            unit = at[0][0].units[at[0][1]] if at else unit
            points = sorted(
                (day(_dt.datetime.fromisoformat(r.date)), r.theta[i], r.std[i], r.date)
                for r, i in at
            )
            ax.errorbar(
                [p[0] for p in points],
                [p[1] for p in points],
                yerr=[2 * p[2] if math.isfinite(p[2]) else 0.0 for p in points],
                fmt="o-",
                ms=3,
                capsize=2,
                label=name.rsplit(".", 1)[0],
            )
            bad = [p for p in points if (name, p[3]) in flagged]
            if bad:
                ax.plot([p[0] for p in bad], [p[1] for p in bad], "o", color="tab:red", ms=7)
        ax.set_title(f"{kind} [{unit}]" if unit else kind, fontsize=9)
        ax.tick_params(labelsize=7)
        ax.legend(fontsize=6, loc="upper left")
    last = {k % _COLUMNS: axes[k // _COLUMNS][k % _COLUMNS] for k in range(len(kinds))}
    for k in range(len(kinds), rows * _COLUMNS):
        axes[k // _COLUMNS][k % _COLUMNS].set_visible(False)
    shown = dates[:: max(1, math.ceil(len(dates) / _MAX_TICKS))]
    axes[-1][0].set_xticks([day(d) for d in shown])
    axes[-1][0].set_xticklabels([d.date().isoformat() for d in shown], fontsize=7)
    for ax in last.values():  # the lowest visible panel of each column
        ax.tick_params(axis="x", labelbottom=True, labelrotation=30)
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
