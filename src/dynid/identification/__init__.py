"""Inverse-model identification: from logs and a robot to identified parameters.

The front door is :func:`identify` (:mod:`dynid.identification.engine`): it resolves the derivative
filter (given, or chosen by :func:`choose_filter`) and runs one :func:`fit`. Drive gains of
current-logging arms, from motions with and without a known payload:
:func:`identify_drive_gains`. Predictions of any
parameter vector along any motion: :func:`predict_at`, :func:`predict_torques`. Contacts and other
external torques in a model's torque residual: :func:`find_external_torques`.
"""

from dynid.identification.autofilter import choose_filter
from dynid.identification.base import BaseParameters, base_parameters, structural_regressor
from dynid.identification.engine import identify, resolve_filter
from dynid.identification.external import (
    ExternalTorque,
    ExternalTorqueDetection,
    find_external_torques,
)
from dynid.identification.fitting import LINEAR_METHODS, MAX_SAMPLES, fit
from dynid.identification.gains import DriveGains, identify_drive_gains
from dynid.identification.predict import predict_at, predict_many, predict_torques
from dynid.identification.reduced import ReducedData
from dynid.identification.result import FilterSelection, IdentificationResult
from dynid.identification.samples import Samples, filter_logs
from dynid.identification.structure import LinearStructure

__all__ = [
    "LINEAR_METHODS",
    "MAX_SAMPLES",
    "BaseParameters",
    "DriveGains",
    "ExternalTorque",
    "ExternalTorqueDetection",
    "FilterSelection",
    "IdentificationResult",
    "LinearStructure",
    "ReducedData",
    "Samples",
    "base_parameters",
    "choose_filter",
    "filter_logs",
    "find_external_torques",
    "fit",
    "identify",
    "identify_drive_gains",
    "predict_at",
    "predict_many",
    "predict_torques",
    "resolve_filter",
    "structural_regressor",
]
