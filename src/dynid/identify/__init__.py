"""Inverse-model identification: from logs and a robot to identified parameters.

The front door is :func:`identify` (:mod:`dynid.identify.engine`): it resolves the derivative
filter (given, or chosen by :func:`choose_filter`) and runs one :func:`fit`. Predictions of any
parameter vector along any motion: :func:`predict_at`, :func:`predict_torques`.
"""

from dynid.identify.autofilter import choose_filter
from dynid.identify.base import BaseParameters, base_parameters, structural_regressor
from dynid.identify.engine import identify, resolve_filter
from dynid.identify.fit import LINEAR_METHODS, MAX_SAMPLES, fit
from dynid.identify.predict import predict_at, predict_many, predict_torques
from dynid.identify.reduced import ReducedData
from dynid.identify.result import FilterSelection, IdentificationResult
from dynid.identify.samples import Samples, filter_logs
from dynid.identify.structure import LinearStructure

__all__ = [
    "LINEAR_METHODS",
    "MAX_SAMPLES",
    "BaseParameters",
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
    "predict_at",
    "predict_many",
    "predict_torques",
    "resolve_filter",
    "structural_regressor",
]
