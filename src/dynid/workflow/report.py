r"""The identification report of ``dynid identify``: torque-fit figures, a terminal table, JSON.

A report gathers what a user checks after identifying a robot:

- the base parameters (the identifiable combinations of the standard parameters, with their
  expressions), their standard errors and relative standard deviations [%], the condition number
  of the column-scaled base regressor;
- how well the identified model predicts the torques, per joint, on the training logs and on
  held-out ``--validate`` logs, against the input URDF's prediction for contrast;
- the derivative filter used and, when it was chosen automatically, every candidate's score;
- warnings: poorly excited joints, poorly identifiable parameters; notes on what was done to the
  logs (resampling, segments).

Torque-fit figures (:class:`TorqueFit`) compare the predicted torques with the measured ones
passed through the same filter's output 0 (the paper's eq. (26): both sides of eq. (25) see the
same low-pass), per joint j over the K samples:

.. math:: \mathrm{RMS}_j = \sqrt{\tfrac1K \sum_k (\tau^f_{kj} - \hat\tau_{kj})^2}, \qquad
   \mathrm{NRMSE}_j = \mathrm{RMS}_j / \sqrt{\tfrac1K \sum_k (\tau^f_{kj})^2},

and overall, all joints pooled, :math:`\sqrt{\sum_j \mathrm{RMS}_j^2 / \sum_j
\overline{(\tau^f_j)^2}}` (the relative RMS error). Simulated logs also carry the noise-free
torques; their figures against that truth (filtered the same way) show the model error without
the measurement noise.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from dynid._util.io import atomic_path
from dynid._version import __version__
from dynid.exceptions import IdentificationError
from dynid.identification.external import ExternalTorque
from dynid.identification.fitting import WARN_REL_STD
from dynid.identification.prior import DETERMINED
from dynid.identification.result import IdentificationResult
from dynid.logs.quality import DataQuality

__all__ = [
    "IdentificationRefused",
    "IdentificationReport",
    "SelfCheck",
    "TorqueFit",
    "torque_fit",
]

# Width of the parameter-expression column of the terminal table.
_EXPR_WIDTH = 52


def _rms(x: np.ndarray) -> np.ndarray:
    return np.sqrt(np.mean(np.square(x), axis=0))


def _ratio(num: np.ndarray, den: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)


def _pooled(num: np.ndarray, den: np.ndarray) -> float:
    d = float(np.sum(den**2))
    return float(np.sqrt(np.sum(num**2) / d)) if d > 0 else float("nan")


def _json_num(x: Any) -> Any:
    """Floats for JSON: NaN and ±inf become None (JSON has neither)."""
    if isinstance(x, np.ndarray):
        return [_json_num(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [_json_num(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if math.isfinite(x) else None
    return x


@dataclass(frozen=True)
class TorqueFit:
    """How well predicted torques match measured ones on one data set, per joint.

    Attributes:
        label: ``"training"``, ``"validation"`` or a log's name.
        sources: the logs the samples come from.
        joint_names: joints, in column order (n).
        n_samples: samples compared (after edge trimming and decimation).
        torque_rms: RMS of the filtered measured torque per joint (n,) [N·m].
        residual_rms: RMS of measured − predicted by the identified model (n,) [N·m].
        prior_residual_rms: the same for the input URDF's parameters (n,) [N·m], if computed.
        truth_torque_rms: RMS of the filtered noise-free torque (n,) [N·m], simulated logs only.
        truth_residual_rms: RMS of noise-free − predicted (n,) [N·m], simulated logs only.
        prior_truth_residual_rms: RMS of noise-free − the input URDF's prediction (n,) [N·m].
        standard_residual_rms: RMS of measured − predicted by the standard part of the
            identified model (what a URDF/MJCF consumer reads of the written file) (n,) [N·m].
    """

    label: str
    sources: tuple[str, ...]
    joint_names: tuple[str, ...]
    n_samples: int
    torque_rms: np.ndarray
    residual_rms: np.ndarray
    prior_residual_rms: np.ndarray | None = None
    truth_torque_rms: np.ndarray | None = None
    truth_residual_rms: np.ndarray | None = None
    prior_truth_residual_rms: np.ndarray | None = None
    standard_residual_rms: np.ndarray | None = None

    @property
    def nrmse(self) -> np.ndarray:
        """Residual RMS over torque RMS per joint (fraction; NaN for a joint without torque)."""
        return _ratio(self.residual_rms, self.torque_rms)

    @property
    def relative_rms(self) -> float:
        """Overall relative RMS error, all joints pooled (fraction)."""
        return _pooled(self.residual_rms, self.torque_rms)

    @property
    def prior_nrmse(self) -> np.ndarray | None:
        """NRMSE per joint of the input URDF's parameters (fraction)."""
        if self.prior_residual_rms is None:
            return None
        return _ratio(self.prior_residual_rms, self.torque_rms)

    @property
    def prior_relative_rms(self) -> float | None:
        """Overall relative RMS error of the input URDF's parameters (fraction)."""
        if self.prior_residual_rms is None:
            return None
        return _pooled(self.prior_residual_rms, self.torque_rms)

    @property
    def standard_nrmse(self) -> np.ndarray | None:
        """NRMSE per joint of the standard part of the identified model (fraction)."""
        if self.standard_residual_rms is None:
            return None
        return _ratio(self.standard_residual_rms, self.torque_rms)

    @property
    def standard_relative_rms(self) -> float | None:
        """Overall relative RMS error of the standard part of the identified model (fraction)."""
        if self.standard_residual_rms is None:
            return None
        return _pooled(self.standard_residual_rms, self.torque_rms)

    @property
    def truth_nrmse(self) -> np.ndarray | None:
        """NRMSE per joint against the noise-free torques (fraction), simulated logs only."""
        if self.truth_residual_rms is None or self.truth_torque_rms is None:
            return None
        return _ratio(self.truth_residual_rms, self.truth_torque_rms)

    @property
    def truth_relative_rms(self) -> float | None:
        """Overall relative RMS error against the noise-free torques (fraction)."""
        if self.truth_residual_rms is None or self.truth_torque_rms is None:
            return None
        return _pooled(self.truth_residual_rms, self.truth_torque_rms)

    @property
    def prior_truth_nrmse(self) -> np.ndarray | None:
        """NRMSE per joint of the input URDF against the noise-free torques (fraction)."""
        if self.prior_truth_residual_rms is None or self.truth_torque_rms is None:
            return None
        return _ratio(self.prior_truth_residual_rms, self.truth_torque_rms)

    @property
    def prior_truth_relative_rms(self) -> float | None:
        """Overall relative RMS error of the input URDF against the noise-free torques."""
        if self.prior_truth_residual_rms is None or self.truth_torque_rms is None:
            return None
        return _pooled(self.prior_truth_residual_rms, self.truth_torque_rms)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form; per-joint figures under ``joints``, fractions as fractions."""
        per_joint = {
            "torque_rms": self.torque_rms,
            "residual_rms": self.residual_rms,
            "nrmse": self.nrmse,
            "prior_residual_rms": self.prior_residual_rms,
            "prior_nrmse": self.prior_nrmse,
            "truth_torque_rms": self.truth_torque_rms,
            "truth_residual_rms": self.truth_residual_rms,
            "truth_nrmse": self.truth_nrmse,
            "prior_truth_residual_rms": self.prior_truth_residual_rms,
            "prior_truth_nrmse": self.prior_truth_nrmse,
            "standard_residual_rms": self.standard_residual_rms,
            "standard_nrmse": self.standard_nrmse,
        }
        present = {k: v for k, v in per_joint.items() if v is not None}
        joints = [
            {"name": name, **{k: _json_num(float(v[j])) for k, v in present.items()}}
            for j, name in enumerate(self.joint_names)
        ]
        out: dict[str, Any] = {
            "label": self.label,
            "sources": list(self.sources),
            "n_samples": self.n_samples,
            "relative_rms": _json_num(self.relative_rms),
            "worst_nrmse": _json_num(_nanmax(self.nrmse)),
            "joints": joints,
        }
        for key in (
            "prior_relative_rms",
            "standard_relative_rms",
            "truth_relative_rms",
            "prior_truth_relative_rms",
        ):
            value = getattr(self, key)
            if value is not None:
                out[key] = _json_num(value)
        if self.truth_nrmse is not None:
            out["truth_worst_nrmse"] = _json_num(_nanmax(self.truth_nrmse))
        return out


def _nanmax(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    return float(np.nanmax(x)) if np.any(np.isfinite(x)) else float("nan")


def torque_fit(
    label: str,
    sources: Sequence[str],
    joint_names: Sequence[str],
    measured: np.ndarray,
    predicted: np.ndarray,
    *,
    prior: np.ndarray | None = None,
    truth: np.ndarray | None = None,
    standard: np.ndarray | None = None,
) -> TorqueFit:
    """Torque-fit figures of one data set from its sample arrays.

    Args:
        label: name of the data set.
        sources: the logs it comes from.
        joint_names: the n joints.
        measured: filtered measured torques (K, n) [N·m].
        predicted: torques predicted by the identified model (K, n) [N·m].
        prior: torques predicted by the input URDF's parameters (K, n) [N·m], if wanted.
        truth: filtered noise-free torques (K, n) [N·m] (simulated logs), if known.
        standard: torques predicted by the standard part of the identified model (K, n) [N·m].

    Returns:
        The :class:`TorqueFit`.
    """
    measured = np.asarray(measured, dtype=float)
    predicted = np.asarray(predicted, dtype=float)
    if measured.shape != predicted.shape or measured.ndim != 2:
        raise ValueError(
            f"measured {measured.shape} and predicted {predicted.shape} torques must be (K, n)"
        )
    prior_arr = None if prior is None else np.asarray(prior, dtype=float)
    truth_arr = None if truth is None else np.asarray(truth, dtype=float)
    return TorqueFit(
        label=label,
        sources=tuple(sources),
        joint_names=tuple(joint_names),
        n_samples=int(measured.shape[0]),
        torque_rms=_rms(measured),
        residual_rms=_rms(measured - predicted),
        prior_residual_rms=None if prior_arr is None else _rms(measured - prior_arr),
        truth_torque_rms=None if truth_arr is None else _rms(truth_arr),
        truth_residual_rms=None if truth_arr is None else _rms(truth_arr - predicted),
        prior_truth_residual_rms=(
            None if truth_arr is None or prior_arr is None else _rms(truth_arr - prior_arr)
        ),
        standard_residual_rms=None
        if standard is None
        else _rms(measured - np.asarray(standard, dtype=float)),
    )


@dataclass(frozen=True)
class SelfCheck:
    """The identified model scored, before anything is written, on data it was not fitted on.

    Attributes:
        held_out: what was held out (the ``--validate`` logs, or a block of the training logs).
        identified: relative RMS torque error of the identified model there (fraction).
        input: the same for the input URDF's parameters (fraction).
        training: relative RMS torque error of the identified model on its training samples.
        refusal: why the model is not written (one line), or None when it passed.
        forced: the model was written despite a refusal (``force``).
        standard: relative RMS torque error there of the standard part of the written file
            (what a URDF/MJCF consumer reads), when it differs from the identified model.
    """

    held_out: str
    identified: float
    input: float
    training: float
    refusal: str | None = None
    forced: bool = False
    standard: float | None = None

    @property
    def passed(self) -> bool:
        """Whether the identified model passed the check."""
        return self.refusal is None

    def to_dict(self) -> dict[str, Any]:
        """JSON-able form (fractions as fractions)."""
        return {
            "held_out": self.held_out,
            "identified_relative_rms": _json_num(self.identified),
            "input_relative_rms": _json_num(self.input),
            "training_relative_rms": _json_num(self.training),
            "standard_relative_rms": _json_num(self.standard),
            "passed": self.passed,
            "refusal": self.refusal,
            "forced": self.forced,
        }

    def line(self) -> str:
        """One line for the terminal report."""
        verdict = "passed"
        if not self.passed:
            verdict = "FAILED (written anyway: --force)" if self.forced else "FAILED"
        standard = (
            ""
            if self.standard is None
            else f", the standard part of the file {_pct(self.standard)} %"
        )
        return (
            f"self-check {verdict}: on {self.held_out} the identified model's torque error is "
            f"{_pct(self.identified)} %{standard}, against {_pct(self.input)} % for the input "
            f"model (training {_pct(self.training)} %)"
        )


@dataclass(frozen=True)
class IdentificationReport:
    """What ``dynid identify`` (and :func:`dynid.identify_robot`) produce.

    Attributes:
        result: the engine's :class:`~dynid.identification.result.IdentificationResult` (θ, standard
            errors, base parameters, condition number, filter, warnings).
        urdf: the input URDF file.
        joint_names: the identified robot's joints (locked joints removed).
        locked: joints locked at fixed positions [rad] (not identified).
        logs: the training logs.
        training: torque fit on the training logs (filtered, trimmed and decimated as identified).
        validation: torque fit per ``--validate`` log, in the order given.
        validation_total: the validation logs pooled (None without validation logs).
        notes: what was done to the logs (resampling, split segments), one line each.
        warnings: poorly excited joints, poorly identifiable parameters, other caveats.
        outputs: what was written: ``"urdf"``, ``"report"``, ``"plots"`` (paths as strings).
        seconds: wall time of the whole call [s].
        self_check: the identified model against the input URDF on held-out data, if run.
        data_quality: rate, jitter, stale samples, gaps, segments, resolution, still joints and
            saturation of every training and held-out log
            (:class:`dynid.logs.quality.DataQuality`).
        samples_used: share of the training logs' time that went into the identification
            (segments long enough for the chosen filter).
        standard: the refit of the standard part of the written file (only the terms its
            format holds: URDF viscous and Coulomb friction, MJCF also the armature), when the
            identified model has other terms; ``None`` when the identified model is the file.
        file_format: ``"urdf"`` or ``"mjcf"``, the format of the input and written model.
        external_torque: the spans of external torque (contacts, pushes, load changes:
            :mod:`dynid.workflow.contacts`) in the training logs, left out of the fit, and in
            the held-out logs, left out of their figures.
        external_share: per log searched, the share of its time inside those spans.
    """

    result: IdentificationResult
    urdf: str | None
    joint_names: tuple[str, ...]
    locked: Mapping[str, float]
    logs: tuple[str, ...]
    training: TorqueFit
    validation: tuple[TorqueFit, ...] = ()
    validation_total: TorqueFit | None = None
    notes: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    outputs: Mapping[str, str | list[str]] = field(default_factory=dict)
    seconds: float = 0.0
    self_check: SelfCheck | None = None
    data_quality: tuple[DataQuality, ...] = ()
    samples_used: float | None = None
    standard: IdentificationResult | None = None
    file_format: str = "urdf"
    external_torque: tuple[ExternalTorque, ...] = ()
    external_share: Mapping[str, float] = field(default_factory=dict)

    @property
    def theta(self) -> np.ndarray:
        """The identified parameters θ (standard parameters: 10 per body, then extras)."""
        return self.result.theta

    @property
    def body_parameters(self) -> np.ndarray:
        """Identified standard parameters per body, (nbodies, 10), ``toDynamicParameters`` order."""
        nb = len(self.joint_names)
        return np.asarray(self.result.theta[: 10 * nb], dtype=float).reshape(nb, 10)

    @property
    def physically_consistent(self) -> bool:
        """Every body's pseudo-inertia positive semi-definite, within rounding.

        Bodies that are point masses (arm4) or whose inertia lies on the triangle-inequality
        boundary (UR5's wrist) have a singular pseudo-inertia; their smallest eigenvalue is then
        rounding noise of either sign, so 1e-10 of the largest is tolerated.
        """
        return bool(self.result.is_physically_consistent(tol=-1e-10))

    def filter_dict(self) -> dict[str, Any]:
        """The derivative filter and, if chosen automatically, every candidate's score."""
        r = self.result
        out: dict[str, Any] = {
            "name": r.filter_name,
            "spec": None if r.filter is None else r.filter.spec,
            "description": r.filter_info,
        }
        if r.filter_selection is not None:
            out["selection"] = r.filter_selection.to_dict()
        return out

    def to_dict(self) -> dict[str, Any]:
        """The JSON report (see the README's "Identifying your robot" for the fields)."""
        r = self.result
        ident = r.to_dict()
        return {
            "dynid_version": __version__,
            "robot": {
                "urdf": self.urdf,
                "joints": list(self.joint_names),
                "locked": dict(self.locked),
            },
            "logs": list(self.logs),
            "method": r.method,
            "filter": self.filter_dict(),
            "joint_terms": ident.get("joint_terms"),
            "n_samples": r.n_samples,
            "rank": r.rank,
            "condition_number": ident["condition_number"],
            "base_parameters": ident.get("base_parameters", []),
            "parameters": ident["parameters"],
            "standard_part": self._standard_dict(),
            "physically_consistent": self.physically_consistent,
            "training": self.training.to_dict(),
            "validation": [v.to_dict() for v in self.validation],
            "validation_total": (
                None if self.validation_total is None else self.validation_total.to_dict()
            ),
            "self_check": None if self.self_check is None else self.self_check.to_dict(),
            "data_quality": {
                "logs": [q.to_dict() for q in self.data_quality],
                "training_samples_used": _json_num(self.samples_used),
                "external_torque": [e.to_dict() for e in self.external_torque],
                "external_torque_share": {k: _json_num(v) for k, v in self.external_share.items()},
            },
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "outputs": {k: v for k, v in self.outputs.items()},
            "seconds": {"identification": r.seconds, "total": self.seconds},
        }

    def _standard_dict(self) -> dict[str, Any] | None:
        """The standard part of the written file, if refitted: its terms and parameters."""
        if self.standard is None:
            return None
        ident = self.standard.to_dict()
        return {
            "format": self.file_format,
            "joint_terms": ident.get("joint_terms"),
            "parameters": ident["parameters"],
        }

    def to_json(self) -> str:
        """The JSON report as text (NaN/inf written as null)."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"

    def write_json(self, path: str | os.PathLike[str]) -> Path:
        """Write the JSON report to ``path`` atomically; return the path."""
        path = Path(path)
        with atomic_path(path) as tmp:
            tmp.write_text(self.to_json(), encoding="utf-8")
        return path

    def table(self, max_rows: int = 80) -> str:
        """The readable terminal report (fixed-width text)."""
        r = self.result
        lines: list[str] = []
        head = f"dynid identify: {self.urdf or 'robot'}, {len(self.joint_names)} joints"
        if self.locked:
            head += f" ({len(self.locked)} locked: {', '.join(self.locked)})"
        lines.append(head)
        lines.append(
            f"  {len(self.logs)} training log(s), {r.n_samples} samples used; method {r.method}; "
            f"identified in {r.seconds:.2f} s ({self.seconds:.2f} s in all)"
        )
        lines.append("")
        lines.extend(self._quality_lines())
        lines.append("")
        lines.extend(self._filter_lines())
        if r.term_selection is not None:
            lines.append("")
            lines.extend(r.term_selection.lines())
        lines.append("")
        lines.extend(self._parameter_lines(max_rows))
        kept = self._kept_lines()
        if kept:
            lines.append("")
            lines.extend(kept)
        lines.append("")
        lines.extend(self._fit_lines())
        if self.self_check is not None:
            lines.append("")
            lines.append(self.self_check.line())
        notes = list(self.notes)
        if notes:
            lines.append("")
            lines.extend(f"note: {n}" for n in notes)
        warnings = self._warning_lines()
        if warnings:
            lines.append("")
            lines.extend(warnings)
        if self.outputs:
            lines.append("")
            for key, value in self.outputs.items():
                shown = ", ".join(value) if isinstance(value, (list, tuple)) else value
                lines.append(f"wrote {key}: {shown}")
        return "\n".join(lines)

    def _quality_lines(self) -> list[str]:
        lines = ["data quality:"]
        for q in self.data_quality:
            lines.extend(f"  {line}" for line in q.lines())
        if self.samples_used is not None:
            lines.append(
                f"  {_pct(self.samples_used)} % of the training logs' time used (segments long "
                "enough for the chosen filter"
                + (", spans of external torque left out)" if self.external_torque else ")")
            )
        training = set(self.logs)
        if self.external_share and not self.external_torque:
            lines.append(f"  external torque: none found in the {len(self.external_share)} logs")
        for span in self.external_torque:
            where = "left out of the fit" if span.log in training else "left out of its figures"
            lines.append(f"  {span.log}: {span.line()}, {where}")
        return lines

    def _filter_lines(self) -> list[str]:
        r = self.result
        sel = r.filter_selection
        if sel is None:
            return [f"filter: {r.filter_name}"]
        lines = [
            f"filter: {r.filter_name}, chosen automatically; candidates by score ({sel.criterion}):"
        ]
        order = np.argsort(np.asarray(sel.scores, dtype=float), kind="stable")
        for rank, i in enumerate(order):
            mark = "*" if sel.candidates[i] == sel.chosen else " "
            lines.append(f"  {mark} {rank + 1:>2}. {sel.candidates[i]:<32} {sel.scores[i]:.4g}")
        return lines

    def _parameter_lines(self, max_rows: int) -> list[str]:
        r = self.result
        cond = r.condition_number
        lines = [
            f"base parameters: {r.rank} (condition number of the scaled base regressor {cond:.4g})"
        ]
        if r.beta is None:
            rows = list(zip(r.names, r.theta, r.std, r.rel_std, strict=True))
            label = "parameter"
        else:
            beta_std, beta_rel_std = r.beta_std, r.beta_rel_std
            assert beta_std is not None and beta_rel_std is not None  # estimated with beta
            rows = list(zip(r.base_names, r.beta, beta_std, beta_rel_std, strict=True))
            label = "base parameter (expression)"
        lines.append(
            f"  {'#':>4} {label:<{_EXPR_WIDTH}} {'value':>12} {'std':>10} {'rel std %':>10}"
        )
        marked = set(r.poorly_identified) if r.beta is not None else set()
        for i, (name, value, std, rel) in enumerate(rows):
            if i >= max_rows:
                lines.append(f"  ... {len(rows) - max_rows} more in the JSON report")
                break
            shown = name if len(name) <= _EXPR_WIDTH else name[: _EXPR_WIDTH - 3] + "..."
            if r.beta is not None:
                flag = " !" if i in marked else " -" if i in r.not_excited else ""
            else:
                flag = " !" if not np.isfinite(rel) or rel > WARN_REL_STD else ""
            tag = f"β{i + 1}" if r.beta is not None else str(i + 1)
            # A relative std beyond REL_STD_CAP (a value indistinguishable from zero) is "-".
            rel_text = (
                f"{'-':>10}" if np.isfinite(std) and not np.isfinite(rel) else _fmt(rel, "10.3g")
            )
            lines.append(
                f"  {tag:>4} {shown:<{_EXPR_WIDTH}} {value:>12.5g} {_fmt(std, '10.3g')} "
                f"{rel_text}{flag}"
            )
        return lines

    def _kept_lines(self) -> list[str]:
        """Which standard parameters the data determine, which stay at the input model."""
        r = self.result
        if r.data_share is None:
            return []
        kept = [n for n, share in zip(r.names, r.data_share, strict=True) if share < DETERMINED]
        shown = ", ".join(kept[:8]) + (f", ... ({len(kept) - 8} more)" if len(kept) > 8 else "")
        line = (
            f"parameters: {len(r.names) - len(kept)} of {len(r.names)} determined by the data; "
            f"{len(kept)} kept at the input model, which the data cannot tell apart from others "
            "(each parameter's data share in the JSON report)"
        )
        return [line] + ([f"  kept: {shown}"] if kept else [])

    def _fit_lines(self) -> list[str]:
        """Per-joint torque table: NRMSE of the input URDF and of the identified model [%]."""
        sets = [self.training]
        if self.validation_total is not None:
            sets.append(self.validation_total)
        total = self.validation_total
        truth = total is not None and total.truth_nrmse is not None
        top = f"  {'':<24} {'τ RMS':>10}"
        sub = f"  {'joint':<24} {'[N·m]':>10}"
        alone = f"{self.file_format.upper()} alone"
        with_standard = [fit.standard_nrmse is not None for fit in sets]
        for fit, extra in zip(sets, with_standard, strict=True):
            top += f" {fit.label:^{35 if extra else 23}}"
            sub += f" {'input':>11} {'identified':>11}" + (f" {alone:>11}" if extra else "")
        if truth:
            top += f" {'validation':>12}"
            sub += f" {'vs truth':>12}"
        lines = [
            "torque prediction, NRMSE per joint [%] = RMS(τf - τ̂) / RMS(τf), τf the measured "
            "torque through the filter's output 0",
            top,
            sub,
        ]

        def cells(fit: TorqueFit, j: int | None) -> str:
            ident = fit.relative_rms if j is None else fit.nrmse[j]
            prior = fit.prior_relative_rms if j is None else _at(fit.prior_nrmse, j)
            text = f" {_pct(prior):>11} {_pct(ident):>11}"
            if fit.standard_nrmse is not None:
                std = fit.standard_relative_rms if j is None else _at(fit.standard_nrmse, j)
                text += f" {_pct(std):>11}"
            return text

        for j, name in enumerate(self.joint_names):
            row = f"  {name:<24} {self.training.torque_rms[j]:>10.4g}"
            for fit in sets:
                row += cells(fit, j)
            if truth and total is not None:
                row += f" {_pct(_at(total.truth_nrmse, j)):>12}"
            lines.append(row)
        row = f"  {'overall (relative RMS)':<24} {'':>10}"
        for fit in sets:
            row += cells(fit, None)
        if truth and total is not None:
            row += f" {_pct(total.truth_relative_rms):>12}"
        lines.append(row)
        if len(self.validation) > 1:
            for fit in self.validation:
                std = (
                    ""
                    if fit.standard_relative_rms is None
                    else f", {self.file_format.upper()} alone {_pct(fit.standard_relative_rms)} %"
                )
                lines.append(
                    f"  validation {', '.join(fit.sources)}: relative RMS "
                    f"{_pct(fit.relative_rms)} %{std} (input {_pct(fit.prior_relative_rms)} %)"
                )
        if any(with_standard):
            lines.append(
                f"  {alone}: the standard part of the written file, refitted with only the terms "
                f"a {self.file_format.upper()} holds (what any {self.file_format.upper()} "
                "consumer reads)"
            )
        if total is None:
            lines.append("  (no --validate logs: training figures only, which flatter the model)")
        return lines

    def _warning_lines(self) -> list[str]:
        # The engine flags each poorly identified base parameter; on a 6-joint arm that can be a
        # dozen lines about near-zero values, so the table gives them as one line (JSON: all).
        poorly = [
            w for w in self.warnings if w.startswith("base parameter") and "poorly identified" in w
        ]
        others = [w for w in self.warnings if w not in poorly]
        lines = [f"warning: {w}" for w in others]
        if poorly:
            lines.append(
                f"warning: {len(poorly)} base parameters poorly identified (marked !: relative "
                f"std above {WARN_REL_STD:g} % and an uncertainty that shows in the torques); "
                "see the JSON report"
            )
        return lines


def _at(x: np.ndarray | None, j: int) -> float:
    return float("nan") if x is None else float(x[j])


def _pct(x: float | None) -> str:
    """A fraction as a percentage with 4 significant digits ("-" if unknown)."""
    if x is None or not np.isfinite(x):
        return "-"
    return f"{100 * x:.4g}"


def _fmt(x: float, spec: str) -> str:
    width = int(spec.split(".")[0])
    return f"{'inf':>{width}}" if not np.isfinite(x) else format(float(x), spec)


class IdentificationRefused(IdentificationError):
    """An identified model that was not written, with the report of what was found.

    Raised after everything else was written (report, plots): the estimate exists but is refused
    as an output, e.g. a model that predicts held-out torques worse than the input, or a
    non-physical OLS estimate for a URDF. It lives here, beside the report it carries, so that
    :mod:`dynid.exceptions` depends on nothing.

    Args:
        message: why, on one line, and what to do.
        report: the identification report.
    """

    def __init__(self, message: str, *, report: IdentificationReport) -> None:
        super().__init__(message)
        self.report = report
