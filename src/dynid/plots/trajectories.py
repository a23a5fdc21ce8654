"""Joint waveforms of a log: positions (the paper's Fig. 4), velocities, accelerations, torques.

Matplotlib is imported only when a figure is made; figures are returned for further use and, with
``path``, written as PNG, SVG or PDF (by suffix), atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import InputError
from dynid.logs.base import Log
from dynid.model.robot import Robot
from dynid.plots._figure import new_figure, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

__all__ = ["QUANTITIES", "plot_waveforms"]

#: Quantities :func:`plot_waveforms` can draw: Log attribute → (symbol, revolute unit, prismatic
#: unit).
QUANTITIES: dict[str, tuple[str, str, str]] = {
    "q": ("q", "rad", "m"),
    "dq": ("q̇", "rad/s", "m/s"),
    "ddq": ("q̈", "rad/s²", "m/s²"),
    "tau": ("τ", "N·m", "N"),
    "q_true": ("q (true)", "rad", "m"),
    "tau_true": ("τ (true)", "N·m", "N"),
}


def _prismatic(robot: Robot | None, names: Sequence[str]) -> np.ndarray:
    """Which joints are prismatic (False for all when no robot is given)."""
    if robot is None:
        return np.zeros(len(names), dtype=bool)
    model = robot.model
    # Pinocchio names prismatic joints JointModelPX/PY/PZ or JointModelPrismaticUnaligned.
    return np.array(
        [model.joints[model.getJointId(n)].shortname().startswith("JointModelP") for n in names],
        dtype=bool,
    )


def _unit(kind: str, prismatic: np.ndarray) -> str:
    _, rev, pri = QUANTITIES[kind]
    if prismatic.all() and prismatic.size:
        return pri
    return rev if not prismatic.any() else f"{rev} or {pri}"


def plot_waveforms(
    log: Log,
    *,
    quantities: Sequence[str] = ("q",),
    robot: Robot | None = None,
    limits: bool = True,
    path: str | os.PathLike[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Plot the log's joint signals against time: one axes per quantity, one line per joint.

    With the default ``quantities=("q",)`` this is the paper's Fig. 4 (waveforms of the joint
    variables φ1..φ4 of the closed-loop simulation).

    Args:
        log: the log.
        quantities: which signals to draw, each a key of :data:`QUANTITIES` (``"q"`` [rad],
            ``"dq"`` [rad/s], ``"ddq"`` [rad/s²], ``"tau"`` [N·m], ``"q_true"``, ``"tau_true"``).
        robot: if given, joints are taken in the robot's order, prismatic joints get [m] / [N]
            units, and (with ``limits``) position limits are drawn as dotted lines where they fall
            inside the plotted range.
        limits: draw the robot's position limits on the position axes.
        path: write the figure there (``.png``, ``.svg`` or ``.pdf``).
        title: figure title (default: the log's source).

    Returns:
        The matplotlib ``Figure``.

    Raises:
        InputError: unknown quantity, or one the log does not hold.
        JointMismatchError: if ``robot`` has joints the log lacks.
    """
    quantities = tuple(quantities)
    if not quantities:
        raise InputError("plot_waveforms: give at least one quantity to plot")
    for kind in quantities:
        if kind not in QUANTITIES:
            raise InputError(
                f"plot_waveforms: unknown quantity {kind!r}; use one of {', '.join(QUANTITIES)}"
            )
        if getattr(log, kind) is None:
            raise InputError(
                f"{log.source or 'log'}: has no {kind} to plot (it holds: "
                f"{', '.join(k for k in QUANTITIES if getattr(log, k) is not None)})",
                file=log.source,
            )
    if robot is not None:
        log = log.select(robot.joint_names)
    prismatic = _prismatic(robot, log.joint_names)
    fig = new_figure(8.0, 0.8 + 2.4 * len(quantities))
    axes = fig.subplots(len(quantities), 1, sharex=True, squeeze=False)[:, 0]
    for ax, kind in zip(axes, quantities, strict=True):
        values = getattr(log, kind)
        symbol = QUANTITIES[kind][0]
        for j, name in enumerate(log.joint_names):
            ax.plot(log.t, values[:, j], label=name, color=f"C{j % 10}", linewidth=1.2)
        ax.set_ylabel(f"{symbol} [{_unit(kind, prismatic)}]")
        ax.grid(True, alpha=0.3)
        if robot is not None and limits and kind in ("q", "q_true"):
            _draw_limits(ax, robot, values)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside right upper", fontsize="small")
    axes[-1].set_xlabel("t [s]")
    axes[-1].set_xlim(log.t[0], log.t[-1])
    fig.suptitle(title if title is not None else (log.source or "joint waveforms"))
    save_figure(fig, path)
    return fig


def _draw_limits(ax: Axes, robot: Robot, values: np.ndarray) -> None:
    """Dotted limit lines in each joint's colour, without widening the data's y-range."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return
    lo, hi = float(finite.min()), float(finite.max())
    pad = 0.08 * max(hi - lo, 1e-6)
    view = (lo - pad, hi + pad)
    for j, (low, up) in enumerate(zip(robot.lower, robot.upper, strict=True)):
        for bound in (low, up):
            if np.isfinite(bound) and view[0] - pad <= bound <= view[1] + pad:
                ax.axhline(bound, color=f"C{j % 10}", linestyle=":", linewidth=1.0)
                view = (min(view[0], bound - pad), max(view[1], bound + pad))
    ax.set_ylim(*view)
