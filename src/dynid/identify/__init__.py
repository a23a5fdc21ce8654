"""Inverse-model identification: from logs and a robot to identified parameters.

The front door is :func:`identify` (:mod:`dynid.identify.engine`): it resolves the derivative
filter (given, or chosen by :func:`choose_filter`) and runs one :func:`fit`. Drive gains of
current-logging arms, from motions with and without a known payload:
:func:`identify_drive_gains`. Predictions of any
parameter vector along any motion: :func:`predict_at`, :func:`predict_torques`.

The package itself is callable as its front door, so that ``dynid.identify(robot, logs)`` and
``from dynid import identify`` work while ``import dynid.identify`` still gives this package (a
function bound to the package's name in ``dynid`` would shadow it).
"""

import sys
import types

from dynid.identify.autofilter import choose_filter
from dynid.identify.base import BaseParameters, base_parameters, structural_regressor
from dynid.identify.engine import identify, resolve_filter
from dynid.identify.fitting import LINEAR_METHODS, MAX_SAMPLES, fit
from dynid.identify.gains import DriveGains, identify_drive_gains
from dynid.identify.predict import predict_at, predict_many, predict_torques
from dynid.identify.reduced import ReducedData
from dynid.identify.result import FilterSelection, IdentificationResult
from dynid.identify.samples import Samples, filter_logs
from dynid.identify.structure import LinearStructure


class _CallableModule(types.ModuleType):
    """This package, callable as :func:`identify`."""

    def __call__(self, *args: object, **kwargs: object) -> IdentificationResult:
        """Identify the parameters of a robot from logs: see :func:`identify`."""
        return identify(*args, **kwargs)  # type: ignore[arg-type]


sys.modules[__name__].__class__ = _CallableModule

__all__ = [
    "LINEAR_METHODS",
    "MAX_SAMPLES",
    "BaseParameters",
    "DriveGains",
    "FilterSelection",
    "IdentificationResult",
    "LinearStructure",
    "ReducedData",
    "Samples",
    "base_parameters",
    "choose_filter",
    "filter_logs",
    "fit",
    "identify",
    "identify_drive_gains",
    "predict_at",
    "predict_many",
    "predict_torques",
    "resolve_filter",
    "structural_regressor",
]
