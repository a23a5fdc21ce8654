"""The fleet's results table: a row per manifest item, written as CSV and Parquet atomically.

Columns, in this order: ``robot, date, log, status, error, seconds, cpu_seconds, filter``,
the validation figures (:data:`dynid.fleet.item.METRICS`), every identified parameter (names in
order of first appearance over the items in manifest order, so the order does not depend on
which item finished first), then the standard error of each (``std:<name>``). An item without a
parameter (an error row, or a robot with other joints) has NaN there.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from dynid._util.io import atomic_path
from dynid._util.optional import optional_import, require
from dynid.fleet.item import METRICS, ItemRecord, parameter_order

if TYPE_CHECKING:
    from pandas import DataFrame

__all__ = ["FIXED_COLUMNS", "STD_PREFIX", "results_frame", "write_results"]

FIXED_COLUMNS = ("robot", "date", "log", "status", "error", "seconds", "cpu_seconds", "filter")
STD_PREFIX = "std:"

pd = optional_import("pandas", "fleet", "the fleet's tables need pandas")
#: Not used here by name: pandas writes Parquet through it.
pyarrow = optional_import("pyarrow", "fleet", "the fleet's Parquet table needs pyarrow")


def results_frame(records: Sequence[ItemRecord]) -> DataFrame:
    """The results table of ``records`` (in the given order: the manifest's)."""
    require(pd, pyarrow)
    names = parameter_order(records)
    nan = math.nan
    rows = []
    for r in records:
        row: dict[str, object] = {
            "robot": r.robot,
            "date": r.date,
            "log": r.log,
            "status": r.status,
            "error": r.error,
            "seconds": r.seconds,
            "cpu_seconds": r.cpu_seconds,
            "filter": r.filter_name,
        }
        row.update({m: r.metrics.get(m, nan) for m in METRICS})
        value = dict(zip(r.names, r.theta, strict=True))
        std = dict(zip(r.names, r.std, strict=True))
        row.update({n: value.get(n, nan) for n in names})
        row.update({STD_PREFIX + n: std.get(n, nan) for n in names})
        rows.append(row)
    columns = [*FIXED_COLUMNS, *METRICS, *names, *(STD_PREFIX + n for n in names)]
    frame = pd.DataFrame(rows, columns=columns)
    for column in ("seconds", "cpu_seconds", *columns[len(FIXED_COLUMNS) :]):
        frame[column] = frame[column].astype(float)
    return frame


def write_results(records: Sequence[ItemRecord], directory: str | os.PathLike[str]) -> list[Path]:
    """Write ``DIRECTORY/results.csv`` and ``results.parquet``, each atomically.

    Returns:
        The two paths.
    """
    frame = results_frame(records)
    directory = Path(directory)
    csv_path = directory / "results.csv"
    parquet_path = directory / "results.parquet"
    with atomic_path(csv_path) as tmp:
        frame.to_csv(tmp, index=False)
    with atomic_path(parquet_path) as tmp:
        frame.to_parquet(tmp, index=False)
    return [csv_path, parquet_path]
