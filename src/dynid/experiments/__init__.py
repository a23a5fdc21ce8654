"""The paper's numerical experiments, as functions returning dataclasses (reused by the CLI)."""

from dynid.experiments.differentiation import (
    PAPER_APPROXIMATION_ERRORS,
    DifferentiationExperiment,
    DifferentiationRow,
    approximation_errors,
    quantize,
    run_differentiation_experiment,
)

__all__ = [
    "PAPER_APPROXIMATION_ERRORS",
    "DifferentiationExperiment",
    "DifferentiationRow",
    "approximation_errors",
    "quantize",
    "run_differentiation_experiment",
]
