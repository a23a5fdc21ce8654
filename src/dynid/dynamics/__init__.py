"""Physics on a Pinocchio model.

Rigid-body inverse and forward dynamics batched over samples (:mod:`~dynid.dynamics.rigid`) and
the joint terms a drive adds (:mod:`~dynid.dynamics.terms`).
"""

from dynid.dynamics.rigid import (
    COULOMB_EPS,
    coulomb_sign,
    forward_dynamics,
    friction_torque,
    gravity_torque,
    inverse_dynamics,
    mass_matrix,
)
from dynid.dynamics.terms import (
    DEFAULT_STRIBECK_VELOCITY,
    FRICTION_MODELS,
    LOAD_TERMS,
    SUFFIX,
    TERMS,
    JointTerms,
    terms_from_flags,
)

__all__ = [
    "COULOMB_EPS",
    "DEFAULT_STRIBECK_VELOCITY",
    "FRICTION_MODELS",
    "LOAD_TERMS",
    "SUFFIX",
    "TERMS",
    "JointTerms",
    "coulomb_sign",
    "forward_dynamics",
    "friction_torque",
    "gravity_torque",
    "inverse_dynamics",
    "mass_matrix",
    "terms_from_flags",
]
