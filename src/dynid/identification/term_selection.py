"""What the choice of joint terms found (:func:`dynid.identification.select.select_joint_terms`).

The result type and the selection's settings it reports, apart from the selection itself so that
:class:`~dynid.identification.result.IdentificationResult` can hold one without depending on the
fitting the selection runs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from dynid.dynamics.terms import JointTerms

__all__ = ["FOLDS", "MIN_GAIN", "TermSelection"]

#: Contiguous blocks of time for the cross-validation.
FOLDS = 5
#: A term is added only if it lowers the cross-validated error by this share of its value.
MIN_GAIN = 0.01


@dataclass(frozen=True)
class TermSelection:
    """Which joint terms the data support, and why.

    Attributes:
        terms: the selected terms (with the load term's reference model, if selected).
        steps: each term added, in order: (joint, term, error before, error after), the errors
            being the cross-validated weighted torque errors relative to the rigid body's.
        not_separable: (joint, term) pairs that cannot be told apart from the link inertias.
        rejected: the best remaining candidate when the selection stopped, with its error (or
            None if every candidate was taken).
        criterion: what the errors are.
    """

    terms: JointTerms
    steps: tuple[tuple[str, str, float, float], ...]
    not_separable: tuple[tuple[str, str], ...]
    rejected: tuple[str, str, float, float] | None
    criterion: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "terms": self.terms.describe(),
            "criterion": self.criterion,
            "steps": [
                {"joint": j, "term": t, "error_before": b, "error_after": a}
                for j, t, b, a in self.steps
            ],
            "not_separable": [{"joint": j, "term": t} for j, t in self.not_separable],
            "stopped_at": None
            if self.rejected is None
            else {
                "joint": self.rejected[0],
                "term": self.rejected[1],
                "error_before": self.rejected[2],
                "error_after": self.rejected[3],
            },
        }

    def lines(self) -> list[str]:
        """Short lines for the terminal report."""
        chosen = {j: t for j, t in self.terms.describe().items()}
        out = [
            "joint terms chosen from the data (cross-validated torque error over "
            f"{FOLDS} blocks of time, each step kept if it gains {100 * MIN_GAIN:.0f} % or more):"
        ]
        for joint, terms in chosen.items():
            out.append(f"  {joint}: {', '.join(terms) if terms else 'rigid body only'}")
        if self.steps:
            last = self.steps[-1][3]
            out.append(
                f"  held-out torque error (RMS) {100 * np.sqrt(last):.3g} % of the rigid body's "
                f"with {len(self.steps)} terms"
            )
        if self.rejected is not None:
            joint, term, before, after = self.rejected
            out.append(
                f"  stopped: the best next term ({joint} {term}) would gain only "
                f"{100 * (1 - after / before):.2g} %"
            )
        if self.not_separable:
            shown = ", ".join(f"{j} {t}" for j, t in self.not_separable)
            out.append(f"  not separable from the link inertias: {shown}")
        return out
