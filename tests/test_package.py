"""The package face: exports imported on first use, and a command line that starts light."""

import importlib
import re
import subprocess
import sys
import types
from pathlib import Path

import pytest

import dynid

HEAVY = ("numpy", "scipy", "pinocchio", "lxml", "matplotlib", "meshcat")


def test_all_is_sorted_and_every_name_resolves_to_its_definition():
    assert dynid.__all__ == sorted(dynid.__all__)
    for name in dynid.__all__:
        value = getattr(dynid, name)
        assert not isinstance(value, types.ModuleType), name
        module = getattr(value, "__module__", None)
        if module is not None and module.startswith("dynid."):
            # Re-exported from a subpackage face, or defined in the module itself.
            assert value is getattr(importlib.import_module(module), name, value)
    assert set(dynid.__all__) <= set(dir(dynid))


def test_identify_and_simulate_are_the_functions():
    import dynid.identification
    from dynid import identify, simulate
    from dynid.identification.engine import identify as function
    from dynid.simulation.simulator import simulate as simulator

    assert identify is function is dynid.identification.identify
    assert simulate is simulator
    assert {"identify", "simulate", "IdentificationResult"} <= set(dynid.__all__)


def test_the_front_door_identifies():
    from dynid import identify, load_robot
    from dynid.simulation.simulator import default_setpoint, simulate

    robot = load_robot("arm4")
    log = simulate(robot, default_setpoint(robot, "fourier", 3.0), 3.0)
    result = identify(robot, log, filter="harris:150:4", method="ols")
    assert isinstance(result, dynid.IdentificationResult)
    assert result.relative_rms < 0.01


def test_unknown_names_raise_attribute_error():
    with pytest.raises(AttributeError, match="module 'dynid' has no attribute 'nothing'"):
        dynid.nothing  # noqa: B018
    with pytest.raises(ImportError):
        from dynid import nothing  # noqa: F401


def test_version_is_the_projects():
    pyproject = (Path(__file__).parents[1] / "pyproject.toml").read_text()
    assert re.search(r'^version = "([^"]+)"', pyproject, re.M).group(1) == dynid.__version__


def _loaded(code):
    probe = f"import sys\n{code}\nprint(sorted(m for m in {HEAVY!r} if m in sys.modules))"
    out = subprocess.run(
        [sys.executable, "-c", probe], capture_output=True, text=True, check=True, timeout=120
    )
    return out.stdout.strip().splitlines()[-1]


def test_import_dynid_loads_no_heavy_package():
    assert _loaded("import dynid") == "[]"


def test_the_command_listing_loads_no_heavy_package():
    # `dynid --help`, `dynid` alone and an unknown command list every command without
    # importing any command's module (`dynid <command> --help` imports what the command needs).
    assert _loaded("import dynid.cli; dynid.cli.build_parser()") == "[]"


def test_first_use_imports_what_the_name_needs():
    assert "'numpy'" in _loaded("from dynid import Robot")


def test_no_face_name_shadows_a_submodule():
    """``import dynid.x.y as m`` must give the module: no package face exports a name ``y``."""
    import pkgutil

    for info in pkgutil.walk_packages(dynid.__path__, "dynid."):
        if not info.ispkg:
            continue
        package = importlib.import_module(info.name)
        subs = {m.name for m in pkgutil.iter_modules(package.__path__)}
        clash = subs & set(getattr(package, "__all__", ()))
        assert not clash, f"{info.name} exports {clash}, the names of its submodules"


def test_a_named_subcommand_builds_only_its_own_parser(monkeypatch):
    # `dynid simulate ...` registers (and imports) only dynid.cli.simulate; help, no
    # command or an unknown one get every subcommand (their listing and error message).
    from dynid import cli

    assert cli._command_name(["simulate", "--out", "a.csv"]) == "simulate"
    assert cli._command_name(["--debug", "paper", "--quick"]) == "paper"
    for argv in ([], ["--help"], ["--version"], ["nosuch"], ["--deb", "simulate"]):
        assert cli._command_name(argv) is None
    parser = cli.build_parser("simulate")
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == ["simulate"]
    sub = next(a for a in cli.build_parser()._actions if a.dest == "command")
    assert list(sub.choices) == list(cli.COMMANDS)
