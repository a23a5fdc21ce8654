"""What a payload identification found: :class:`PayloadResult`."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dynid._util.io import atomic_path
from dynid._version import __version__
from dynid.model.parametrization import DYNAMIC_PARAMETER_NAMES

if TYPE_CHECKING:
    from dynid.identification.result import FilterSelection
    from dynid.payload.known import KnownRobot
    from dynid.workflow.report import TorqueFit

__all__ = ["PayloadResult"]


def _num(x: Any) -> Any:
    """JSON numbers: arrays as nested lists, NaN and ±inf as None."""
    if isinstance(x, np.ndarray):
        return [_num(v) for v in x.tolist()]
    if isinstance(x, (list, tuple)):
        return [_num(v) for v in x]
    if isinstance(x, (float, np.floating)):
        return float(x) if np.isfinite(x) else None
    return x


def _pct(x: float | None) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{100 * x:.4g} %"


@dataclass(frozen=True)
class PayloadResult:
    """A payload identified from logs of a robot carrying it.

    Attributes:
        link: the link the payload is fixed to.
        joint: the joint whose body carries it (the link's parent joint).
        mass: payload mass [kg].
        com: centre of mass in the link's frame (3,) [m].
        inertia: inertia about the centre of mass, in the link's axes (3, 3) [kg·m²].
        mass_std: standard error of the mass [kg] (least-squares covariance; it treats the
            filtered, decimated samples as independent, so it is a lower bound).
        com_std: standard errors of the centre of mass (3,) [m] (likewise).
        inertia_std: standard errors of the inertia's elements (3, 3) [kg·m²] (likewise).
        parameters: the payload's 10 standard parameters in the joint frame, about its origin
            (``Inertia.toDynamicParameters()`` order) [kg, kg·m, kg·m²].
        parameters_std: their standard errors (10,).
        constrained: whether the physical-consistency constraint was active (the
            unconstrained least-squares estimate was no rigid body, so the estimate is the
            closest physical one, fitted by the log-Cholesky parametrization).
        filter: name of the derivative filter.
        filter_selection: how it was chosen (automatic choice), if it was.
        n_samples: samples fitted (after edge trimming and decimation).
        condition_number: of the payload's column-scaled, weighted 10-column regressor.
        training: torque fit on the training logs: ``predicted`` with the payload, ``prior``
            the robot without it.
        validation: the same on the held-out logs, if any.
        known: the robot's model held fixed (rigid bodies, joint terms and their sources).
        urdf: the robot's model file.
        logs: training logs.
        validate: held-out logs.
        warnings: caveats (poorly determined inertia, a report of another model, ...).
        notes: what was done to the data (segments left out, ...).
        seconds: wall-clock time of the identification [s].
    """

    link: str
    joint: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray
    mass_std: float
    com_std: np.ndarray
    inertia_std: np.ndarray
    parameters: np.ndarray
    parameters_std: np.ndarray
    constrained: bool
    filter: str
    filter_selection: FilterSelection | None
    n_samples: int
    condition_number: float
    training: TorqueFit
    validation: TorqueFit | None
    known: KnownRobot
    urdf: str | None = None
    logs: tuple[str, ...] = ()
    validate: tuple[str, ...] = ()
    warnings: tuple[str, ...] = ()
    notes: tuple[str, ...] = ()
    seconds: float = 0.0

    @property
    def principal_moments(self) -> np.ndarray:
        """Principal moments of inertia about the centre of mass (3,), ascending [kg·m²]."""
        return np.linalg.eigvalsh(self.inertia)

    @property
    def with_payload(self) -> float:
        """Relative RMS torque error with the payload: held-out logs if any, else training."""
        fit = self.validation if self.validation is not None else self.training
        return fit.relative_rms

    @property
    def without_payload(self) -> float:
        """The same for the robot without the payload."""
        fit = self.validation if self.validation is not None else self.training
        assert fit.prior_relative_rms is not None
        return fit.prior_relative_rms

    def to_dict(self) -> dict[str, Any]:
        """The JSON report: ``{"payload": {"link", "mass", "com", "inertia"}, ...}``."""

        def fit(f: TorqueFit | None) -> dict[str, Any] | None:
            if f is None:
                return None
            out = f.to_dict()
            # TorqueFit's "prior" is the robot without the payload: say so by name.
            out["with_payload"] = out["relative_rms"]
            out["without_payload"] = out.get("prior_relative_rms")
            if "truth_relative_rms" in out:
                out["with_payload_truth"] = out["truth_relative_rms"]
                out["without_payload_truth"] = out.get("prior_truth_relative_rms")
            return out

        return {
            "payload": {
                "link": self.link,
                "mass": _num(float(self.mass)),
                "com": _num(np.asarray(self.com)),
                "inertia": _num(np.asarray(self.inertia)),
            },
            "dynid_version": __version__,
            "std": {
                "mass": _num(float(self.mass_std)),
                "com": _num(np.asarray(self.com_std)),
                "inertia": _num(np.asarray(self.inertia_std)),
                "note": "least-squares standard errors (samples taken as independent): lower "
                "bounds",
            },
            "principal_moments": _num(self.principal_moments),
            "joint": self.joint,
            "joint_frame_parameters": [
                {"name": n, "value": _num(float(v)), "std": _num(float(s))}
                for n, v, s in zip(
                    DYNAMIC_PARAMETER_NAMES, self.parameters, self.parameters_std, strict=True
                )
            ],
            "physically_consistent": True,
            "constrained": self.constrained,
            "filter": {
                "name": self.filter,
                "selection": None
                if self.filter_selection is None
                else self.filter_selection.to_dict(),
            },
            "n_samples": self.n_samples,
            "condition_number": _num(float(self.condition_number)),
            "robot": {
                "urdf": self.urdf,
                "report": self.known.report,
                "joint_terms": self.known.describe(),
            },
            "logs": list(self.logs),
            "validate": list(self.validate),
            "training": fit(self.training),
            "validation": fit(self.validation),
            "warnings": list(self.warnings),
            "notes": list(self.notes),
            "seconds": self.seconds,
        }

    def to_json(self) -> str:
        """The JSON report as text."""
        return json.dumps(self.to_dict(), indent=2, ensure_ascii=False, allow_nan=False) + "\n"

    def write_json(self, path: str | os.PathLike[str]) -> Path:
        """Write the JSON report to ``path`` atomically; return the path."""
        path = Path(path)
        with atomic_path(path) as tmp:
            tmp.write_text(self.to_json(), encoding="utf-8")
        return path

    def lines(self) -> list[str]:
        """The readable report, one line each."""
        c, cs = 1e3 * np.asarray(self.com), 1e3 * np.asarray(self.com_std)
        moments = ", ".join(f"{v:.4g}" for v in self.principal_moments)
        out = [
            f"payload on {self.link} (body of {self.joint}), filter {self.filter}, "
            f"{self.n_samples} samples, {self.seconds:.2f} s",
            f"  mass        {self.mass:.6g} kg ± {self.mass_std:.2g}",
            "  COM         ["
            + ", ".join(f"{v:.4g}" for v in c)
            + "] mm ± ["
            + ", ".join(f"{v:.2g}" for v in cs)
            + f"] in {self.link}'s frame",
            f"  inertia about the COM: principal moments {moments} kg·m²"
            + (" (on the physical-consistency bound)" if self.constrained else ""),
        ]
        for i, row in enumerate(np.asarray(self.inertia)):
            head = "  I_C         " if i == 0 else "              "
            out.append(head + "[" + ", ".join(f"{v:11.4e}" for v in row) + "]")
        if self.known.terms.width:
            kept = ", ".join(sorted({t for ts in self.known.terms.terms for t in ts}))
            out.append(f"  joint terms kept from the robot's model: {kept}")
        for label, f in (("training", self.training), ("validation", self.validation)):
            if f is None:
                continue
            text = (
                f"  torque error ({label}): {_pct(f.relative_rms)} with the payload, "
                f"{_pct(f.prior_relative_rms)} without"
            )
            if f.truth_relative_rms is not None:
                text += (
                    f" (noise-free torques: {_pct(f.truth_relative_rms)}, "
                    f"{_pct(f.prior_truth_relative_rms)})"
                )
            out.append(text)
        out.extend(f"warning: {w}" for w in self.warnings)
        out.extend(f"note: {n}" for n in self.notes)
        return out
