"""Figures of ``dynid paper --plots``: Fig. 1, Fig. 4 and the parameter errors per method.

Fig. 1 is :func:`dynid.paper.filter_plots.plot_frequency_response`, Fig. 4 (joint waveforms) is
:func:`dynid.plots.trajectories.plot_waveforms` on each excitation's log, and the parameter errors
are :func:`dynid.plots.identification.plot_method_errors` over the rows of one log of a
:class:`~dynid.paper.run.PaperResult` — with the paper's two published noisy estimates beside ours
for its own (steps) excitation.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynid.exceptions import InputError
from dynid.model.robot import load_robot
from dynid.paper.filter_plots import plot_frequency_response
from dynid.paper.run import PAPER_ESTIMATES, PaperResult
from dynid.plots._figure import save_figure
from dynid.plots.identification import plot_method_errors
from dynid.plots.trajectories import plot_waveforms

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "ERRORS",
    "FIG1",
    "FIG4",
    "method_errors",
    "plot_paper_errors",
    "write_paper_figures",
]

FIG1 = "fig1_frequency_response.png"
FIG4 = "fig4_waveforms_{excitation}.png"
ERRORS = "parameter_errors_{excitation}.png"
# The published estimates shown next to ours on the noisy steps log (the paper's own setting).
PAPER_NOISY = ("filters, noise", "finite differences, noise")


def method_errors(result: PaperResult, excitation: str) -> tuple[str, dict[str, np.ndarray]]:
    """Relative parameter errors (θ̂ − θ)/θ per method on the noisiest log of ``excitation``.

    Args:
        result: a :class:`~dynid.paper.run.PaperResult`.
        excitation: one of its excitations.

    Returns:
        The log used (``"quantized+noise"`` if present, else ``"quantized"``, else ``"exact"``)
        and ``{row label: errors (8,)}`` for every method but the exact derivatives; on the
        quantised + noise steps log, the paper's two noisy estimates are added as
        ``"paper: ..."``.

    Raises:
        InputError: if the result has no row for ``excitation``.
    """
    rows = [r for r in result.rows if r.excitation == excitation]
    if not rows:
        raise InputError(f"no identification rows for excitation {excitation!r}")
    present = {r.log for r in rows}
    log = next(name for name in ("quantized+noise", "quantized", "exact") if name in present)
    truth = np.asarray(result.theta_true, dtype=float)
    errors = {
        r.label: r.rel_errors(truth)
        for r in rows
        if r.log == log and r.method != "exact-derivatives"
    }
    if excitation == "steps" and log == "quantized+noise":
        for label in PAPER_NOISY:
            errors[f"paper: {label}"] = (np.asarray(PAPER_ESTIMATES[label]) - truth) / truth
    return log, errors


def plot_paper_errors(
    result: PaperResult, excitation: str, path: str | os.PathLike[str] | None = None
) -> Figure:
    """Bars of |relative parameter error| [%] per method (see :func:`method_errors`).

    Returns:
        The matplotlib ``Figure`` (bar ``k`` of method ``m`` is patch ``m * 8 + k``).
    """
    log, errors = method_errors(result, excitation)
    if not errors:
        raise InputError(f"no derivative-method rows for excitation {excitation!r}")
    fig = plot_method_errors(
        errors, result.names, title=f"arm4 parameter errors, {excitation} excitation, {log} log"
    )
    # plot_method_errors widens the figure with every method; 12 in keeps it legible on a page.
    fig.set_size_inches(12.0, 4.5)
    save_figure(fig, path)
    return fig


def write_paper_figures(result: PaperResult, directory: str | os.PathLike[str]) -> list[Path]:
    """Write Fig. 1, and Fig. 4 and the parameter errors of every excitation, into ``directory``.

    The directory is created if missing (its parent must exist). Files are PNG, written
    atomically: :data:`FIG1`, :data:`FIG4` and :data:`ERRORS` with the excitation's name.

    Returns:
        The paths written.
    """
    out = Path(directory)
    if out.exists() and not out.is_dir():
        raise InputError(f"{out}: exists and is not a directory", file=str(out))
    out.mkdir(exist_ok=True)
    written = [plot_frequency_response(out / FIG1)]
    robot = load_robot("arm4")
    for excitation, log in result.logs.items():
        path = out / FIG4.format(excitation=excitation)
        plot_waveforms(log, robot=robot, path=path, title=f"Fig. 4: joint waveforms ({log.source})")
        written.append(path)
        if any(r.excitation == excitation and r.method != "exact-derivatives" for r in result.rows):
            path = out / ERRORS.format(excitation=excitation)
            plot_paper_errors(result, excitation, path=path)
            written.append(path)
    return written
