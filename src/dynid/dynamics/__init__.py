"""Physics on a Pinocchio model.

Rigid-body inverse and forward dynamics batched over samples (:mod:`~dynid.dynamics.rigid`) and
the joint terms a drive adds, each defined once (:mod:`~dynid.dynamics.terms`).
"""

from dynid.dynamics.rigid import (
    forward_dynamics,
    gravity_torque,
    inverse_dynamics,
    mass_matrix,
    rnea,
)
from dynid.dynamics.terms import (
    COULOMB_EPS,
    DEFAULT_STRIBECK_VELOCITY,
    FRICTION_MODELS,
    LOAD_TERMS,
    SUFFIX,
    TERM_TABLE,
    TERMS,
    JointTerms,
    Term,
    coulomb_sign,
    terms_from_flags,
)

__all__ = [
    "COULOMB_EPS",
    "DEFAULT_STRIBECK_VELOCITY",
    "FRICTION_MODELS",
    "LOAD_TERMS",
    "SUFFIX",
    "TERMS",
    "TERM_TABLE",
    "JointTerms",
    "Term",
    "coulomb_sign",
    "forward_dynamics",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
    "rnea",
    "terms_from_flags",
]
