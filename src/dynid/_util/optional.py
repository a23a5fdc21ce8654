"""Packages of the optional extras: imported on first use, or a one-line error naming the extra.

A module that needs a package of an extra of ``pyproject.toml`` imports it at its top through
:func:`optional_import`::

    figure = optional_import("matplotlib.figure", "plots", "plots need matplotlib")

That imports nothing yet. The first attribute read (``figure.Figure``) imports the module, or
raises :class:`~dynid.exceptions.MissingDependencyError`::

    plots need matplotlib: pip install "dynid[plots]"

which the command line prints as its one-line error. A module that serves with or without its
extra (the paper's table without its figures, ``dynid identify`` without ``--plots``) therefore
imports in a core install, and a command that does not use an extra does not pay for importing
it (matplotlib, Dask and pandas take about 0.5 s each).
"""

from __future__ import annotations

import importlib
from types import ModuleType
from typing import Any

from dynid.exceptions import MissingDependencyError

__all__ = ["EXTRAS", "OptionalModule", "optional_import", "require"]

#: The extras of ``pyproject.toml`` that hold optional packages, and what each serves.
EXTRAS: dict[str, str] = {
    "ros": "ROS 1 and ROS 2 bags (rosbags)",
    "plots": "figures: dynid plot, --plots of identify, paper and filters (matplotlib)",
    "fast-csv": "multi-threaded reading of large CSV logs (pyarrow)",
    "fleet": "dynid fleet and dynid benchmark on Dask, result tables, progress bars "
    "(dask[distributed], pandas, pyarrow, tqdm)",
}


class OptionalModule:
    """A module of an extra, imported when one of its attributes is first read.

    Args:
        name: the module (``"matplotlib.figure"``).
        extra: the extra of ``pyproject.toml`` that installs it (a key of :data:`EXTRAS`).
        needs: what needs it, as the message begins (``"plots need matplotlib"``).
    """

    __slots__ = ("_extra", "_module", "_name", "_needs")

    def __init__(self, name: str, extra: str, needs: str) -> None:
        if extra not in EXTRAS:
            raise ValueError(f"unknown extra {extra!r}; use one of: {', '.join(EXTRAS)}")
        self._name = name
        self._extra = extra
        self._needs = needs
        self._module: ModuleType | None = None

    def _load(self) -> ModuleType:
        """The module, imported now if it was not yet (not ``load``: that may be the module's).

        Raises:
            MissingDependencyError: the module cannot be imported (the extra is not installed).
        """
        if self._module is None:
            try:
                self._module = importlib.import_module(self._name)
            except ImportError as err:
                raise MissingDependencyError(
                    f'{self._needs}: pip install "dynid[{self._extra}]"'
                ) from err
        return self._module

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__"):  # introspection (copy, pickle, doc tools) must not import
            raise AttributeError(attr)
        return getattr(self._load(), attr)

    def __repr__(self) -> str:
        state = "imported" if self._module is not None else "not imported yet"
        return f"<optional module {self._name!r} of dynid[{self._extra}], {state}>"


def optional_import(name: str, extra: str, needs: str) -> OptionalModule:
    """Module ``name`` of ``extra``, imported on first use (see the module docstring)."""
    return OptionalModule(name, extra, needs)


def require(*modules: OptionalModule) -> None:
    """Import ``modules`` now: a missing extra is reported before any work starts.

    Raises:
        MissingDependencyError: for the first module that cannot be imported.
    """
    for module in modules:
        module._load()
