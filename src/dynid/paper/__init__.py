"""The paper (Cedro & Janecki) end to end.

The arm4 identification table, the filter experiments, the tables and figures.
"""

from dynid.paper.experiments import (
    DifferentiationExperiment,
    approximation_errors,
    run_differentiation_experiment,
)
from dynid.paper.run import (
    EXCITATIONS,
    LOGS,
    METHODS,
    THETA_TRUE,
    PaperResult,
    PaperRow,
    identify_log,
    make_logs,
    run_paper,
)
from dynid.paper.tables import format_report, markdown_table

__all__ = [
    "EXCITATIONS",
    "LOGS",
    "METHODS",
    "THETA_TRUE",
    "DifferentiationExperiment",
    "PaperResult",
    "PaperRow",
    "approximation_errors",
    "format_report",
    "identify_log",
    "make_logs",
    "markdown_table",
    "run_differentiation_experiment",
    "run_paper",
]
