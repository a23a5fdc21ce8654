r"""What a linear identification needs that does not depend on the data, computed once.

The base parameters of a parametrization (:mod:`dynid.identification.base`) follow from the model's
kinematics alone, through a regressor at random motions (the *structural* regressor). The
automatic filter choice rehearses ~30 identifications of the same robot; each used to rebuild
both. A :class:`LinearStructure` is built once per :func:`dynid.identification.identify` call and
shared by every rehearsal and the final fit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynid.identification.base import BaseParameters, base_parameters, structural_regressor
from dynid.identification.regressor import RegressorOptions, regressor_options

if TYPE_CHECKING:
    import pinocchio as pin

    from dynid.model.parametrization import Parametrization

__all__ = ["LinearStructure"]


@dataclass(frozen=True)
class LinearStructure:
    """The base parameters of a linear parametrization and the regressor they come from.

    Attributes:
        options: the regressor's extra columns (armature, friction) of the parametrization.
        reference: the structural regressor (N·n, p) at random motions.
        base: the base parameters (:class:`~dynid.identification.base.BaseParameters`).
        base_names: the readable expression of every base parameter.
    """

    options: RegressorOptions
    reference: np.ndarray
    base: BaseParameters
    base_names: tuple[str, ...]

    @classmethod
    def of(cls, model: pin.Model, param: Parametrization) -> LinearStructure:
        """The structure of ``param`` on ``model`` (only its kinematics and limits matter)."""
        options = regressor_options(param)
        reference = structural_regressor(model, **options)
        if reference.shape[1] != param.size:
            raise ValueError(
                f"the regressor has {reference.shape[1]} columns but the parametrization "
                f"{param.size} parameters"
            )
        base = base_parameters(reference, param.names)
        return cls(
            options=options,
            reference=reference,
            base=base,
            base_names=tuple(base.expressions()),
        )

    @property
    def reference_rms(self) -> np.ndarray:
        """RMS of every base column under the random motions (r,)."""
        ref = self.base.columns(self.reference)
        return np.sqrt(np.mean(ref**2, axis=0))
