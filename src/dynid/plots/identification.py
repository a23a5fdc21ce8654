"""Figures of identification results: torque fit and residuals, parameters, errors per method.

The functions take plain arrays, so that they serve ``dynid identify --plots`` and ``dynid paper
--plots`` as well as library users:

- :func:`plot_torque_fit`: measured against predicted joint torques, per joint and per data set
  (training, validation), with the residuals below; the paper's quality factor (25) is the mean
  square of these residuals.
- :func:`plot_parameters`: identified parameters with error bars against reference values.
- :func:`plot_method_errors`: relative parameter errors per derivative method (as in the paper's
  comparison of the regressive filters with finite differences).
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING

import numpy as np

from dynid._util.runs import true_runs
from dynid.exceptions import InputError
from dynid.plots._figure import new_figure, save_figure

if TYPE_CHECKING:
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure
    from numpy.typing import ArrayLike

__all__ = ["plot_method_errors", "plot_parameters", "plot_torque_fit"]


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else float("nan")


def plot_torque_fit(
    fits: Mapping[str, tuple[ArrayLike, ...]],
    joint_names: Sequence[str],
    *,
    units: Sequence[str] | str = "N·m",
    path: str | os.PathLike[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Measured and predicted torques of every joint, with residuals, for each data set.

    One column per data set (e.g. ``"training"``, ``"validation"``); per joint a torque axes
    (measured solid, predicted dashed; the title gives the RMS residual and its ratio to the RMS
    torque) above a residual axes (measured − predicted). Torque axes of one joint share their
    y-range across data sets.

    Args:
        fits: data set label → ``(t, measured, predicted)`` or ``(t, measured, predicted,
            external)``: times (K,) [s], torques (K, n) [N·m], and optionally a mask (K,) of the
            samples inside spans of external torque, shaded on every axes and left out of the
            RMS figures of the titles.
        joint_names: the n joint names, in column order.
        units: unit of every joint's torque, or one per joint (``"N"`` for prismatic joints).
        path: write the figure there (``.png``, ``.svg`` or ``.pdf``).
        title: figure title.

    Returns:
        The matplotlib ``Figure`` (axes in row-major order: joint 1 torque row, joint 1 residual
        row, joint 2 torque row, ...).

    Raises:
        InputError: if no data set is given or the arrays' shapes disagree.
    """
    names = tuple(joint_names)
    n = len(names)
    if not fits or n == 0:
        raise InputError("plot_torque_fit: give at least one data set and one joint")
    unit_list = [units] * n if isinstance(units, str) else list(units)
    if len(unit_list) != n:
        raise InputError(f"plot_torque_fit: {len(unit_list)} units for {n} joints")
    data = _data_sets(fits, n)
    cols = len(data)
    fig = new_figure(4.6 * cols + 0.6, 2.3 * n + 0.6)
    grid = fig.add_gridspec(2 * n, cols, height_ratios=[3, 1] * n)
    first_torque: list[Axes | None] = [None] * n
    for c, (label, (t, meas, pred, shaded)) in enumerate(data.items()):
        res = meas - pred
        spans = _runs(t, shaded)
        above: Axes | None = None
        for j in range(n):
            ax = fig.add_subplot(grid[2 * j, c], sharex=above, sharey=first_torque[j])
            first_torque[j] = first_torque[j] or ax
            above = ax
            ax.plot(t, meas[:, j], color="C0", linewidth=1.2, label="measured")
            ax.plot(t, pred[:, j], color="C1", linewidth=1.2, linestyle="--", label="predicted")
            _shade(ax, spans, label="external torque (left out)")
            rms_res, rms_tau = _rms(res[~shaded, j]), _rms(meas[~shaded, j])
            ratio = f", {100 * rms_res / rms_tau:.2g} %" if rms_tau > 0 else ""
            head = f"{label}: " if j == 0 else ""
            ax.set_title(
                f"{head}{names[j]}  (RMS residual {rms_res:.3g} {unit_list[j]}{ratio})",
                fontsize="medium",
            )
            ax.set_ylabel(f"τ [{unit_list[j]}]")
            ax.grid(True, alpha=0.3)
            ax.tick_params(labelbottom=False)
            if j == 0 and c == 0:
                ax.legend(loc="upper right", fontsize="small")
            rax = fig.add_subplot(grid[2 * j + 1, c], sharex=ax)
            rax.plot(t, res[:, j], color="0.35", linewidth=1.0)
            _shade(rax, spans)
            rax.axhline(0.0, color="black", linewidth=0.6)
            rax.set_ylabel(f"res. [{unit_list[j]}]", fontsize="small")
            rax.grid(True, alpha=0.3)
            if j < n - 1:
                rax.tick_params(labelbottom=False)
            above = rax
        assert above is not None  # a robot has at least one joint
        above.set_xlabel("t [s]")
        above.set_xlim(t[0], t[-1])
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    return fig


def _data_sets(
    fits: Mapping[str, tuple[ArrayLike, ...]], n: int
) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]]:
    """Each data set as arrays (t, measured, predicted, shaded), the shapes checked."""
    data = {}
    for label, fit in fits.items():
        if len(fit) not in (3, 4):
            raise InputError(
                f"plot_torque_fit: data set {label!r}: give (t, measured, predicted[, external])"
            )
        t = np.asarray(fit[0], dtype=float).reshape(-1)
        meas = np.asarray(fit[1], dtype=float).reshape(t.size, -1)
        pred = np.asarray(fit[2], dtype=float).reshape(t.size, -1)
        if meas.shape != (t.size, n) or pred.shape != (t.size, n):
            raise InputError(
                f"plot_torque_fit: data set {label!r}: measured {meas.shape} and predicted "
                f"{pred.shape} torques must both be (samples={t.size}, joints={n})"
            )
        shaded = np.zeros(t.size, dtype=bool) if len(fit) == 3 else np.asarray(fit[3], dtype=bool)
        if shaded.shape != (t.size,):
            raise InputError(
                f"plot_torque_fit: data set {label!r}: external mask {shaded.shape}, need "
                f"({t.size},)"
            )
        data[label] = (t, meas, pred, shaded)
    return data


def _runs(t: np.ndarray, mask: np.ndarray) -> list[tuple[float, float]]:
    """The time ranges where ``mask`` holds, as (first, last) sample times."""
    starts, stops = true_runs(mask)
    return [(float(t[a]), float(t[b - 1])) for a, b in zip(starts, stops, strict=True)]


def _shade(ax: Axes, spans: Sequence[tuple[float, float]], label: str | None = None) -> None:
    for i, (a, b) in enumerate(spans):
        ax.axvspan(a, b, color="C3", alpha=0.15, linewidth=0, label=label if i == 0 else None)


def plot_parameters(
    names: Sequence[str],
    identified: ArrayLike,
    *,
    reference: ArrayLike | None = None,
    std: ArrayLike | None = None,
    units: Sequence[str] | None = None,
    sigma: float = 2.0,
    path: str | os.PathLike[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Identified parameters with error bars against reference values, one small panel each.

    Parameters differ in unit and magnitude (kg, m, kg·m²) and may be zero, so each gets its own
    panel and y-scale: the identified value as a point with an error bar of ±``sigma`` standard
    errors, the reference value as a dashed line, and the relative error in the panel's title.

    Args:
        names: the p parameter names.
        identified: identified values (p,).
        reference: reference (true or nominal) values (p,), if known.
        std: standard errors of the identified values (p,), if known.
        units: unit of each parameter (e.g. ``"kg"``, ``"m"``), shown in the titles.
        sigma: error-bar half-width in standard errors.
        path: write the figure there (``.png``, ``.svg`` or ``.pdf``).
        title: figure title.

    Returns:
        The matplotlib ``Figure`` with one axes per parameter.

    Raises:
        InputError: if the array lengths disagree with ``names``.
    """
    names = tuple(names)
    p = len(names)
    ident = _vector("identified", identified, p)
    ref = None if reference is None else _vector("reference", reference, p)
    err = None if std is None else sigma * np.abs(_vector("std", std, p))
    if units is not None and len(units) != p:
        raise InputError(f"plot_parameters: {len(units)} units for {p} parameters")
    if p == 0:
        raise InputError("plot_parameters: no parameters to plot")
    ncols = min(p, 4 if p <= 8 else 6)
    nrows = -(-p // ncols)
    fig = new_figure(2.1 * ncols + 0.4, 2.0 * nrows + 0.7)
    axes = fig.subplots(nrows, ncols, squeeze=False).reshape(-1)
    for i, ax in enumerate(axes):
        if i >= p:
            ax.set_visible(False)
            continue
        unit = f" [{units[i]}]" if units is not None and units[i] else ""
        ax.errorbar(
            [0.0],
            [ident[i]],
            yerr=None if err is None else [err[i]],
            fmt="o",
            color="C0",
            capsize=4,
            label=f"identified ± {sigma:g}σ" if err is not None else "identified",
        )
        heading = f"{names[i]}{unit}"
        if ref is not None:
            ax.axhline(ref[i], color="C3", linestyle="--", linewidth=1.2, label="reference")
            if ref[i] != 0:
                heading += f"\n{100 * (ident[i] - ref[i]) / abs(ref[i]):+.3g} %"
        ax.set_title(heading, fontsize="medium")
        ax.set_xlim(-1.0, 1.0)
        ax.set_xticks([])
        ax.grid(True, axis="y", alpha=0.3)
        ax.ticklabel_format(axis="y", useOffset=False)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="outside lower center", ncols=len(labels), fontsize="small")
    if title:
        fig.suptitle(title)
    save_figure(fig, path)
    return fig


def plot_method_errors(
    errors: Mapping[str, ArrayLike],
    parameter_names: Sequence[str],
    *,
    log_scale: bool = True,
    path: str | os.PathLike[str] | None = None,
    title: str | None = None,
) -> Figure:
    """Relative parameter errors per derivative method, as grouped bars.

    Args:
        errors: method label → relative errors (p,) as fractions, ``(θ̂ - θ) / |θ|``; bars show
            their magnitude in percent.
        parameter_names: the p parameter names (the groups on the x axis).
        log_scale: logarithmic y axis (errors often span several decades).
        path: write the figure there (``.png``, ``.svg`` or ``.pdf``).
        title: figure title.

    Returns:
        The matplotlib ``Figure``; bar ``k`` of method ``m`` is patch ``m * p + k``.

    Raises:
        InputError: if no method is given or an error array's length disagrees with the names.
    """
    names = tuple(parameter_names)
    p = len(names)
    if not errors or p == 0:
        raise InputError("plot_method_errors: give at least one method and one parameter")
    table = {label: 100.0 * np.abs(_vector(label, values, p)) for label, values in errors.items()}
    m = len(table)
    fig = new_figure(max(6.0, 0.75 * p * max(m, 2) / 2 + 2.0), 3.8)
    ax = fig.subplots()
    width = 0.8 / m
    x = np.arange(p)
    for k, (label, values) in enumerate(table.items()):
        ax.bar(x + (k - (m - 1) / 2) * width, values, width=width, label=label, color=f"C{k}")
    ax.set_xticks(x, names)
    ax.set_ylabel("|relative error| [%]")
    if log_scale:
        ax.set_yscale("log")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend(fontsize="small")
    if title:
        ax.set_title(title)
    save_figure(fig, path)
    return fig


def _vector(name: str, values: ArrayLike, length: int) -> np.ndarray:
    arr = np.asarray(values, dtype=float).reshape(-1)
    if arr.size != length:
        raise InputError(f"{name}: {arr.size} values for {length} parameters")
    return arr
