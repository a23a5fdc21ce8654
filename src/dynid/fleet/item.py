"""One fleet item identified, as a plain record: what a worker returns and ``items/`` keeps.

:func:`identify_item` runs on a Dask worker (a spawned process: it must be importable, as it is
here). It calls :func:`dynid.workflow.identify.identify_robot` with the item's options and turns any
outcome into an :class:`ItemRecord`: ``ok``; ``refused`` (the self-check refused the model: the
estimate is kept, with the reason); ``error`` (any exception, on one line: a bad log, a robot
that does not load, a bug), so that one item never stops the batch.

Records are JSON files (:meth:`ItemRecord.write`, atomic): the tables and the drift are rebuilt
from them, and a rerun skips the items whose record exists.
"""

from __future__ import annotations

import json
import math
import os
import time
import warnings
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._util.io import atomic_path
from dynid.exceptions import DynidError
from dynid.workflow.identify import identify_robot
from dynid.workflow.report import IdentificationRefused, IdentificationReport

if TYPE_CHECKING:
    from dynid.fleet.manifest import FleetItem

__all__ = [
    "METRICS",
    "STATUSES",
    "ItemRecord",
    "error_record",
    "identify_item",
    "one_line",
    "parameter_order",
]

#: ``ok``: identified and accepted; ``refused``: identified, the self-check refused the model;
#: ``error``: no identification.
STATUSES = ("ok", "refused", "error")
#: The validation figures of a record, in table order (fractions; NaN where not computed).
METRICS = (
    "train_rel_rms",
    "validate_rel_rms",
    "validate_input_rel_rms",
    "selfcheck_rel_rms",
    "selfcheck_input_rel_rms",
    "condition_number",
    "n_samples",
)


def one_line(err: BaseException) -> str:
    """The exception's message on one line (its type when it has no message)."""
    text = " ".join(str(err).split())
    return text or type(err).__name__


@dataclass(frozen=True)
class ItemRecord:
    """The outcome of one item.

    Attributes:
        key: the item's key (:attr:`dynid.fleet.manifest.FleetItem.key`).
        robot: the robot's name.
        date: ISO date of the logs.
        log: the manifest's ``log`` cell.
        status: one of :data:`STATUSES`.
        error: one line: why it failed or was refused ("" when ok).
        seconds: wall time of the identification [s].
        cpu_seconds: CPU time of the worker process meanwhile [s] (all its threads: on a busy
            machine, the wall time grows and this does not).
        metrics: :data:`METRICS` → value (relative RMS errors as fractions).
        filter_name: the derivative filter used (e.g. the one the automatic choice picked).
        names: identified parameter names (``link.m``, ``joint.fv``, ...).
        units: their units.
        theta: identified values, in ``names`` order.
        std: their standard errors (inf where not identifiable from the logs).
    """

    key: str
    robot: str
    date: str
    log: str
    status: str
    error: str = ""
    seconds: float = 0.0
    cpu_seconds: float = 0.0
    metrics: dict[str, float] = field(default_factory=dict)
    filter_name: str = ""
    names: tuple[str, ...] = ()
    units: tuple[str, ...] = ()
    theta: tuple[float, ...] = ()
    std: tuple[float, ...] = ()

    def to_json(self) -> str:
        """The record as JSON (non-finite numbers as strings, which :meth:`read` restores)."""

        def num(x: float) -> float | str:
            return x if math.isfinite(x) else repr(float(x))

        data = asdict(self)
        data["metrics"] = {k: num(v) for k, v in self.metrics.items()}
        data["theta"] = [num(v) for v in self.theta]
        data["std"] = [num(v) for v in self.std]
        return json.dumps(data, indent=1) + "\n"

    def write(self, directory: str | os.PathLike[str]) -> Path:
        """Write ``DIRECTORY/<key>.json`` atomically (a crash leaves no half-written record)."""
        path = Path(directory) / f"{self.key}.json"
        with atomic_path(path) as tmp:
            tmp.write_text(self.to_json())
        return path

    @classmethod
    def read(cls, path: str | os.PathLike[str]) -> ItemRecord:
        """Read a record written by :meth:`write`."""
        data = json.loads(Path(path).read_text())
        data["metrics"] = {k: float(v) for k, v in data["metrics"].items()}
        for name in ("names", "units"):
            data[name] = tuple(data[name])
        for name in ("theta", "std"):
            data[name] = tuple(float(v) for v in data[name])
        return cls(**data)


def _metrics(report: IdentificationReport) -> dict[str, float]:
    nan = float("nan")
    total = report.validation_total
    check = report.self_check
    result = report.result

    def value(x: float | None) -> float:
        return nan if x is None else float(x)

    return {
        "train_rel_rms": float(report.training.relative_rms),
        "validate_rel_rms": nan if total is None else float(total.relative_rms),
        "validate_input_rel_rms": nan if total is None else value(total.prior_relative_rms),
        "selfcheck_rel_rms": nan if check is None else float(check.identified),
        "selfcheck_input_rel_rms": nan if check is None else float(check.input),
        "condition_number": float(result.condition_number),
        "n_samples": float(result.n_samples),
    }


def _from_report(
    item: FleetItem,
    report: IdentificationReport,
    status: str,
    error: str,
    seconds: tuple[float, float],
) -> ItemRecord:
    result = report.result
    return ItemRecord(
        key=item.key,
        robot=item.robot,
        date=item.date_text,
        log=item.log,
        status=status,
        error=error,
        seconds=seconds[0],
        cpu_seconds=seconds[1],
        metrics=_metrics(report),
        filter_name=str(result.filter_name),
        names=tuple(result.names),
        units=tuple(result.units),
        theta=tuple(float(v) for v in result.theta),
        std=tuple(float(v) for v in result.std),
    )


def identify_item(item: FleetItem) -> ItemRecord:
    """Identify one manifest row (on a worker); never raises for a failing item.

    BLAS runs on one thread (as :func:`~dynid.workflow.identify.identify_robot` always does), so the
    result does not depend on the cores a worker happens to have.
    """
    t0, c0 = time.perf_counter(), time.process_time()

    def spent() -> tuple[float, float]:
        return time.perf_counter() - t0, time.process_time() - c0

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the report holds the warnings that matter
            report = identify_robot(
                item.urdf,
                list(item.logs),
                validate=list(item.validate),
                progress=False,
                **item.options.identify_options(),  # type: ignore[arg-type]
            )
    except IdentificationRefused as err:
        return _from_report(item, err.report, "refused", one_line(err), spent())
    except Exception as err:  # one item must never stop the batch
        seconds, cpu = spent()
        message = one_line(err)
        if not isinstance(err, DynidError):
            message = f"{type(err).__name__}: {message}"
        return error_record(item, message, seconds=seconds, cpu_seconds=cpu)
    return _from_report(item, report, "ok", "", spent())


def error_record(
    item: FleetItem, message: str, *, seconds: float = 0.0, cpu_seconds: float = 0.0
) -> ItemRecord:
    """The error record of an item (its worker's time, where it was measured)."""
    return ItemRecord(
        key=item.key,
        robot=item.robot,
        date=item.date_text,
        log=item.log,
        status="error",
        error=message,
        seconds=seconds,
        cpu_seconds=cpu_seconds,
    )


def parameter_order(records: Sequence[ItemRecord]) -> list[str]:
    """Every parameter name of ``records``, in order of first appearance (deterministic)."""
    return list(dict.fromkeys(n for r in records for n in r.names))
