"""Figure creation and saving shared by the plot modules.

Figures are built with ``matplotlib.figure.Figure`` directly, not pyplot: no global state, no GUI
backend needed (Agg-safe), and the caller's own backend is left alone. Matplotlib (the ``plots``
extra) is imported when the first figure is made.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._util.io import atomic_path
from dynid._util.optional import optional_import
from dynid.exceptions import InputError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = ["FORMATS", "new_figure", "save_figure"]

figure = optional_import("matplotlib.figure", "plots", "plots need matplotlib")

#: File formats the plots are written in, chosen by the suffix of the output path.
FORMATS = (".png", ".svg", ".pdf")


def new_figure(width: float, height: float) -> Figure:
    """A matplotlib ``Figure`` of ``width`` × ``height`` inches with constrained layout.

    Raises:
        MissingDependencyError: if matplotlib is not installed.
    """
    return figure.Figure(figsize=(width, height), layout="constrained")


def save_figure(fig: Figure, path: str | os.PathLike[str] | None) -> Path | None:
    """Write ``fig`` to ``path`` (PNG, SVG or PDF by suffix), atomically; do nothing for None.

    Raises:
        InputError: if the suffix is not one of :data:`FORMATS`, or the directory is missing.
    """
    if path is None:
        return None
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise InputError(
            f"{path}: unknown image format {suffix or '(none)'!r}; use one of {', '.join(FORMATS)}",
            file=str(path),
        )
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=suffix[1:], dpi=150)
    return path
