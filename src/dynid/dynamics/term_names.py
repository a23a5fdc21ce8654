"""Names of the joint terms, shared by :mod:`dynid.dynamics.terms`, the drive-gain fit and CLI.

Why this module is not part of :mod:`dynid.dynamics.terms`: that module loads numpy, and ``dynid
--help`` builds the parser of every command, so ``dynid.cli.gains`` must get the names without it.
This module imports nothing, so the library and the command line read the same names from one
place. The public names are re-exported by :mod:`dynid.dynamics.terms` and
:mod:`dynid.identification.gains`; use them from there.
"""

from __future__ import annotations

__all__ = ["DRIVE_GAIN_TERMS", "LOAD_TERMS", "TERMS"]

#: Every joint term, in column order.
TERMS = (
    "armature",
    "viscous",
    "coulomb",
    "offset",
    "coulomb_dir",
    "stribeck",
    "load_motoring",
    "load_braking",
)
#: The terms whose column needs the rigid-body torque of a reference model.
LOAD_TERMS = ("load_motoring", "load_braking")
#: The joint terms the drive-gain fit gives every joint by default.
DRIVE_GAIN_TERMS = ("viscous", "coulomb", "offset")
