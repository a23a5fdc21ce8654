"""The frozen :class:`IdentificationResult` and its readable / JSON forms."""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from dynid.identification.prior import DETERMINED

if TYPE_CHECKING:
    from dynid.filters.base import DerivativeFilter
    from dynid.identification.base import BaseParameters
    from dynid.identification.term_selection import TermSelection
    from dynid.model.parametrization import Parametrization

__all__ = ["FilterSelection", "IdentificationResult"]


@dataclass(frozen=True)
class FilterSelection:
    """How the derivative filter was chosen automatically.

    Attributes:
        chosen: name of the chosen filter.
        candidates: names of the candidates, in the order tried.
        scores: criterion of each candidate (lower is better; see
            :mod:`dynid.identification.autofilter`).
        criterion: what the score is.
    """

    chosen: str
    candidates: tuple[str, ...]
    scores: tuple[float, ...]
    criterion: str

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form."""
        return {
            "chosen": self.chosen,
            "criterion": self.criterion,
            "candidates": [
                {"filter": c, "score": float(s)}
                for c, s in zip(self.candidates, self.scores, strict=True)
            ],
        }


@dataclass(frozen=True)
class IdentificationResult:
    """Identified parameters and what a user inspects next.

    Attributes:
        names: parameter names (p,).
        units: parameter units (p,).
        theta: estimated parameters (p,) — the parametrization's θ (standard parameters for linear
            models: 10 per body, then armature and friction).
        std: standard errors of ``theta`` (p,); ``inf`` where the data do not determine a
            parameter (it then keeps its prior value).
        joint_names: joints, in torque column order.
        residual_rms: RMS of τ^f − τ̂ per joint on the training samples [N·m].
        torque_rms: RMS of τ^f per joint on the training samples [N·m].
        n_samples: samples used (after edge trimming and decimation).
        filter_name: name of the derivative filter used.
        filter_info: its description (JSON-able).
        method: ``"ols"``, ``"wls"``, ``"consistent"`` or ``"nls"``.
        seconds: wall time of the identification [s].
        condition_number: of the column-scaled (base) regressor or Jacobian.
        rank: number of identifiable (base) parameters.
        base_names: readable expression of each base parameter (linear models).
        beta: base-parameter estimates (linear models).
        beta_std: their standard errors.
        warnings: poorly identifiable parameters, poorly excited joints, solver notes.
        filter_selection: how the filter was chosen, if automatically.
        prior: the starting model's parameters (p,).
        parametrization: the parametrization θ belongs to.
        filter: the derivative filter used (``None``: the logs' ground-truth derivatives).
        stride: decimation after filtering (every ``stride``-th sample was used).
        base: the base parameters of a linear parametrization (``None`` for nonlinear ones).
        weights: per-joint weights of the weighted fits (n,) [1/(N·m)], if any.
        solver_evaluations: function evaluations of the iterative solver, if one ran.
        notes: what was done to the data (segments too short for the filter, dropped).
        term_selection: how the joint terms were chosen, if automatically.
        poorly_identified: indices of the base parameters whose uncertainty is large and shows
            in the torques (the one list behind the warnings and the report's ``!`` marks).
        not_excited: indices of the base parameters the data do not excite (kept at the prior).
        data_share: per parameter, the share of its information that comes from the data, in
            [0, 1] (the consistent method; :func:`dynid.identification.prior.data_share`): where
            it is below :data:`~dynid.identification.prior.DETERMINED`, the parameter is kept
            from the input model.
    """

    names: tuple[str, ...]
    units: tuple[str, ...]
    theta: np.ndarray
    std: np.ndarray
    joint_names: tuple[str, ...]
    residual_rms: np.ndarray
    torque_rms: np.ndarray
    n_samples: int
    filter_name: str
    filter_info: dict[str, Any]
    method: str
    seconds: float
    condition_number: float
    rank: int
    base_names: tuple[str, ...] = ()
    beta: np.ndarray | None = None
    beta_std: np.ndarray | None = None
    warnings: tuple[str, ...] = ()
    filter_selection: FilterSelection | None = None
    prior: np.ndarray | None = None
    parametrization: Parametrization | None = None
    filter: DerivativeFilter | None = None
    stride: int = 1
    base: BaseParameters | None = None
    weights: np.ndarray | None = None
    solver_evaluations: int | None = None
    notes: tuple[str, ...] = ()
    term_selection: TermSelection | None = None
    poorly_identified: tuple[int, ...] = ()
    not_excited: tuple[int, ...] = ()
    data_share: np.ndarray | None = None

    @property
    def extra(self) -> dict[str, Any]:
        """Deprecated: the typed fields as a dict (the result's old ``extra`` field).

        Use ``filter``, ``parametrization``, ``stride``, ``base``, ``weights`` and
        ``solver_evaluations`` instead.
        """
        warnings.warn(
            "IdentificationResult.extra is deprecated; use its typed fields (filter, "
            "parametrization, stride, base, weights, solver_evaluations)",
            DeprecationWarning,
            stacklevel=2,
        )
        out: dict[str, Any] = {
            "filter": self.filter,
            "parametrization": self.parametrization,
            "stride": self.stride,
        }
        if self.base is not None:
            out["base"] = self.base
        if self.weights is not None:
            out["weights"] = self.weights
        if self.solver_evaluations is not None:
            out["solver_evaluations"] = self.solver_evaluations
        return out

    @property
    def rel_std(self) -> np.ndarray:
        """Relative standard deviation of each parameter [%] (``inf`` where not identified)."""
        return _rel(self.std, self.theta)

    @property
    def separable(self) -> np.ndarray:
        """Whether each standard parameter is identified on its own (p,).

        False for the parameters that only act in combination with others (the dependent
        columns of the base parameters, e.g. the first joint's rotor inertia, which adds to its
        link's), whose value is the prior's, and for those the data do not excite.
        """
        return np.isfinite(self.std)

    @property
    def beta_rel_std(self) -> np.ndarray | None:
        """Relative standard deviation of each base parameter [%]."""
        if self.beta is None or self.beta_std is None:
            return None
        return _rel(self.beta_std, self.beta)

    @property
    def nrmse(self) -> np.ndarray:
        """Residual RMS over torque RMS per joint (fraction, training samples)."""
        return self.residual_rms / np.where(self.torque_rms > 0, self.torque_rms, 1.0)

    @property
    def relative_rms(self) -> float:
        """Overall residual RMS over torque RMS, all joints pooled (fraction)."""
        den = float(np.sqrt(np.sum(self.torque_rms**2)))
        return float(np.sqrt(np.sum(self.residual_rms**2))) / den if den > 0 else 0.0

    def value(self, name: str) -> float:
        """The estimate of parameter ``name``."""
        return float(self.theta[self.names.index(name)])

    def is_physically_consistent(self, tol: float = 0.0) -> bool:
        """Whether every body's standard parameters have a positive-definite pseudo-inertia.

        Only meaningful for standard inertial parametrizations (names ``<body>.m`` ...); True for
        others.
        """
        return not self.nonphysical_bodies(tol)

    def nonphysical_bodies(self, tol: float = 0.0) -> tuple[str, ...]:
        """Bodies whose standard parameters are no rigid body (pseudo-inertia not positive).

        A body passes when the smallest eigenvalue of its pseudo-inertia exceeds ``tol`` times
        the largest (a negative ``tol`` admits rounding around singular bodies).
        """
        out = []
        for i, name in enumerate(self.names):
            if not name.endswith(".m"):
                continue
            block = self.theta[i : i + 10]
            if block.size < 10:
                out.append(name[:-2])
                continue
            ev = np.linalg.eigvalsh(pin.PseudoInertia.FromDynamicParameters(block).toMatrix())
            if ev.min() <= tol * max(ev.max(), 1e-300):
                out.append(name[:-2])
        return tuple(out)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (numbers as floats; ``inf`` as ``None``)."""

        def num(x: Any) -> Any:
            arr = np.asarray(x, dtype=float)
            out = np.where(np.isfinite(arr), arr, np.nan).tolist()
            return _nan_to_none(out)

        d: dict[str, Any] = {
            "method": self.method,
            "filter": self.filter_name,
            "filter_info": self.filter_info,
            "seconds": self.seconds,
            "n_samples": self.n_samples,
            "condition_number": _finite_or_none(self.condition_number),
            "rank": self.rank,
            "parameters": [
                {
                    "name": n,
                    "unit": u,
                    "value": v,
                    "std": s,
                    "rel_std_percent": r,
                    "separable": k,
                    **({} if d is None else {"data_share": d, "source": _source(d)}),
                }
                for n, u, v, s, r, k, d in zip(
                    self.names,
                    self.units,
                    num(self.theta),
                    num(self.std),
                    num(self.rel_std),
                    self.separable.tolist(),
                    [None] * len(self.names)
                    if self.data_share is None
                    else self.data_share.tolist(),
                    strict=True,
                )
            ],
            "joints": [
                {"name": j, "residual_rms": r, "torque_rms": t, "nrmse": e}
                for j, r, t, e in zip(
                    self.joint_names,
                    num(self.residual_rms),
                    num(self.torque_rms),
                    num(self.nrmse),
                    strict=True,
                )
            ],
            "relative_rms": self.relative_rms,
            "warnings": list(self.warnings),
        }
        if self.beta is not None:
            d["base_parameters"] = [
                {
                    "expression": e,
                    "value": v,
                    "std": s,
                    "rel_std_percent": r,
                    "poorly_identified": i in self.poorly_identified,
                    "excited": i not in self.not_excited,
                }
                for i, (e, v, s, r) in enumerate(
                    zip(
                        self.base_names,
                        num(self.beta),
                        num(self.beta_std),
                        num(self.beta_rel_std),
                        strict=True,
                    )
                )
            ]
        if self.filter_selection is not None:
            d["filter_selection"] = self.filter_selection.to_dict()
        if self.term_selection is not None:
            d["joint_terms"] = self.term_selection.to_dict()
        return d

    def summary(self, max_rows: int = 60) -> str:
        """A readable table of the estimates (base parameters for linear models)."""
        lines = [
            f"method {self.method}, filter {self.filter_name}, {self.n_samples} samples, "
            f"{self.seconds:.2f} s, rank {self.rank}, condition number {self.condition_number:.3g}"
        ]
        if self.beta is not None:
            beta_std, beta_rel_std = self.beta_std, self.beta_rel_std
            assert beta_std is not None and beta_rel_std is not None  # estimated with beta
            rows = zip(self.base_names, self.beta, beta_std, beta_rel_std, strict=True)
            head = f"{'base parameter':<48} {'value':>12} {'std':>10} {'rel std %':>9}"
        else:
            rows = zip(
                (f"{n} [{u}]" for n, u in zip(self.names, self.units, strict=True)),
                self.theta,
                self.std,
                self.rel_std,
                strict=True,
            )
            head = f"{'parameter':<48} {'value':>12} {'std':>10} {'rel std %':>9}"
        lines.append(head)
        for i, (name, v, s, r) in enumerate(rows):
            if i >= max_rows:
                lines.append(f"... ({len(self.theta)} in all; see the JSON report)")
                break
            label = name if len(name) <= 48 else name[:45] + "..."
            lines.append(f"{label:<48} {v:>12.5g} {s:>10.3g} {r:>9.3g}")
        lines.append(f"{'joint':<24} {'residual RMS':>13} {'torque RMS':>11} {'NRMSE %':>8}")
        for j, r, t, e in zip(
            self.joint_names, self.residual_rms, self.torque_rms, self.nrmse, strict=True
        ):
            lines.append(f"{j:<24} {r:>13.4g} {t:>11.4g} {100 * e:>8.3f}")
        lines.extend(f"warning: {w}" for w in self.warnings)
        return "\n".join(lines)


#: A relative standard deviation above this [%] says only that the value is indistinguishable
#: from zero; it is reported as such (inf), not as a number like 1.7e+35 %.
REL_STD_CAP = 1e4


def _source(share: float) -> str:
    """``"data"`` where the data determine a parameter, else ``"input model"``."""
    return "data" if share >= DETERMINED else "input model"


def _rel(std: np.ndarray, value: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rel = np.where(np.abs(value) > 0, 100.0 * np.asarray(std) / np.abs(value), np.inf)
    return np.where(rel > REL_STD_CAP, np.inf, rel)


def _finite_or_none(x: float) -> float | None:
    return float(x) if np.isfinite(x) else None


def _nan_to_none(x: Any) -> Any:
    if isinstance(x, list):
        return [_nan_to_none(v) for v in x]
    return None if isinstance(x, float) and np.isnan(x) else x
