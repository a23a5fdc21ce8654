"""The extras' packages (dynid._util.optional): imported on first use, or one line naming it."""

import re
import sys
from pathlib import Path

import pytest

from dynid._util.optional import EXTRAS, OptionalModule, optional_import, require
from dynid.exceptions import MissingDependencyError

PYPROJECT = Path(__file__).parents[1] / "pyproject.toml"


def test_nothing_is_imported_before_an_attribute_is_read(monkeypatch):
    monkeypatch.delitem(sys.modules, "colorsys", raising=False)
    module = optional_import("colorsys", "plots", "colours need colorsys")
    assert "colorsys" not in sys.modules
    assert "not imported yet" in repr(module)
    assert module.rgb_to_hsv(1.0, 0.0, 0.0) == (0.0, 1.0, 1.0)
    assert "colorsys" in sys.modules and "imported" in repr(module)


def test_a_missing_package_is_one_line_naming_the_extra(monkeypatch):
    for name in ("matplotlib", "matplotlib.figure"):  # as if it were not installed
        monkeypatch.setitem(sys.modules, name, None)
    figure = optional_import("matplotlib.figure", "plots", "plots need matplotlib")
    with pytest.raises(MissingDependencyError) as caught:
        figure.Figure  # noqa: B018
    assert str(caught.value) == 'plots need matplotlib: pip install "dynid[plots]"'
    assert isinstance(caught.value, ImportError)
    assert isinstance(caught.value.__cause__, ImportError)
    with pytest.raises(MissingDependencyError, match=r"dynid\[plots\]"):
        require(optional_import("colorsys", "plots", "x"), figure)


def test_introspection_does_not_import(monkeypatch):
    for name in ("matplotlib", "matplotlib.figure"):
        monkeypatch.setitem(sys.modules, name, None)
    figure = optional_import("matplotlib.figure", "plots", "plots need matplotlib")
    assert getattr(figure, "__wrapped__", None) is None
    assert not hasattr(figure, "__sphinx_mock__")


def test_an_unknown_extra_is_refused():
    with pytest.raises(ValueError, match="unknown extra 'plot'"):
        OptionalModule("matplotlib", "plot", "plots need matplotlib")


def _project():
    tomllib = pytest.importorskip("tomllib")  # Python 3.11+
    return tomllib.loads(PYPROJECT.read_text())["project"]


def _extras():
    return _project()["optional-dependencies"]


def test_every_extra_is_declared_and_all_and_test_install_them():
    extras = _extras()
    assert set(EXTRAS) <= set(extras)
    (everything,) = extras["all"]
    listed = re.fullmatch(r"dynid\[(.*)\]", everything).group(1).split(",")
    assert sorted(listed) == sorted(EXTRAS)
    assert "dynid[all]" in extras["test"]


def test_the_core_holds_no_package_of_an_extra():
    project = _project()
    core = {re.split(r"[\[<>=]", d)[0] for d in project["dependencies"]}
    optional = {re.split(r"[\[<>=]", d)[0] for name in EXTRAS for d in _extras()[name]}
    assert core.isdisjoint(optional), core & optional
