"""``run_fleet``: every manifest row identified on Dask, resumable; tables, drift and plots.

Steps:

1. **read and check the manifest** (:func:`dynid.fleet.manifest.read_manifest`): a bad
   manifest stops here, before any cluster is started;
2. **skip what is done**: an item whose record ``DIR/items/<key>.json`` exists is not run again
   (the key changes with the row, its options and its files, see
   :attr:`~dynid.fleet.manifest.FleetItem.key`);
3. **identify the rest on Dask** (:mod:`dynid.fleet.cluster`: ``Client.submit`` per item,
   ``as_completed``); each record is written atomically as soon as it arrives, so an interrupted
   run loses only the items in flight;
4. **rebuild the tables** from the records of the manifest's items, in manifest order:
   ``results.csv``, ``results.parquet`` (:mod:`dynid.fleet.tables`), ``drift.csv``
   (:mod:`dynid.fleet.drift`) and a figure per robot (:mod:`dynid.fleet.plots`), each written to
   a temporary file and renamed, so no table is ever half-written.

The results do not depend on the number of workers: each item is computed alone, with BLAS on
one thread, and the tables follow the manifest's order, not the completion order.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from dynid._util.progress import terminal_bar
from dynid.exceptions import InputError
from dynid.fleet.cluster import dask_client, run_tasks
from dynid.fleet.drift import DEFAULT_SIGMA, Drift, detect_drift, write_drift
from dynid.fleet.item import ItemRecord, error_record, identify_item, one_line
from dynid.fleet.manifest import FleetItem, ItemOptions, Manifest, read_manifest
from dynid.fleet.plots import write_drift_plots
from dynid.fleet.tables import write_results

__all__ = ["FleetResult", "run_fleet"]

ITEMS = "items"


@dataclass(frozen=True)
class FleetResult:
    """What :func:`run_fleet` did.

    Attributes:
        manifest: the checked manifest.
        records: one per item, in manifest order.
        drifts: the drift comparisons (:func:`~dynid.fleet.drift.detect_drift`).
        sigma: the drift threshold K used.
        computed: items identified by this run.
        skipped: items whose record a previous run had written.
        outputs: the files written (tables, drift, plots).
        seconds: wall time of the run [s].
    """

    manifest: Manifest
    records: tuple[ItemRecord, ...]
    drifts: tuple[Drift, ...]
    sigma: float
    computed: int
    skipped: int
    outputs: tuple[Path, ...] = field(default=())
    seconds: float = 0.0

    @property
    def failed(self) -> tuple[ItemRecord, ...]:
        """The items that are not ``ok`` (errors and refused models)."""
        return tuple(r for r in self.records if r.status != "ok")

    def summary(self, max_errors: int = 10) -> str:
        """A short table per robot for the terminal: items, outcomes, flagged changes."""
        head = ("robot", "items", "ok", "refused", "error", "dates", "flagged", "largest change")
        lines = []
        for robot in self.manifest.robots:
            mine = [r for r in self.records if r.robot == robot]
            ok = [r for r in mine if r.status == "ok"]
            drifts = [d for d in self.drifts if d.robot == robot]
            flagged = [d for d in drifts if d.flagged]
            dates = sorted({r.date for r in ok})
            span = f"{dates[0]}..{dates[-1]}" if len(dates) > 1 else (dates[0] if dates else "-")
            top = max(drifts, key=lambda d: d.z, default=None)
            largest = "-" if top is None else f"{top.parameter} {top.z:.1f}σ ({top.date_to})"
            lines.append(
                (
                    robot,
                    str(len(mine)),
                    str(len(ok)),
                    str(sum(r.status == "refused" for r in mine)),
                    str(sum(r.status == "error" for r in mine)),
                    span,
                    str(len(flagged)),
                    largest,
                )
            )
        widths = [max(len(row[i]) for row in (head, *lines)) for i in range(len(head))]
        text = [
            "  ".join(c.ljust(w) for c, w in zip(row, widths, strict=True)).rstrip()
            for row in (head, *lines)
        ]
        text.insert(1, "  ".join("-" * w for w in widths))
        text.append(
            f"{len(self.records)} items: {self.computed} identified now, {self.skipped} done "
            f"before; drift threshold {self.sigma:g}σ"
        )
        failed = self.failed
        for r in failed[:max_errors]:
            text.append(f"  {r.status}: {r.robot} {r.date} {r.log}: {r.error}")
        if len(failed) > max_errors:
            text.append(f"  ... and {len(failed) - max_errors} more (see results.csv)")
        return "\n".join(text)


class _Bar:
    """A tqdm bar over the items, on a terminal only."""

    def __init__(self, total: int, done: int, enabled: bool) -> None:
        self.bar = terminal_bar(enabled, total=total, initial=done, desc="dynid fleet", unit="item")

    def update(self, record: ItemRecord) -> None:
        if self.bar is not None:
            self.bar.set_postfix_str(f"{record.robot} {record.date}: {record.status}")
            self.bar.update(1)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def _done(items: Sequence[FleetItem], directory: Path, retry_errors: bool) -> dict[str, ItemRecord]:
    out = {}
    for item in items:
        path = directory / f"{item.key}.json"
        if not path.is_file():
            continue
        try:
            record = ItemRecord.read(path)
        except (ValueError, KeyError, TypeError):
            continue  # unreadable (not one of ours): identified again, and overwritten
        if retry_errors and record.status == "error":
            continue
        out[item.key] = record
    return out


def _worker_failed(err: BaseException) -> str:
    return f"worker failed: {type(err).__name__}: {one_line(err)}"


def _output_directory(out: str | os.PathLike[str]) -> Path:
    """``out`` as the output directory: a directory, or a new one in an existing directory."""
    directory = Path(out)
    if directory.exists() and not directory.is_dir():
        raise InputError(f"{directory}: --out must be a directory", file=str(directory))
    if not directory.parent.is_dir():
        raise InputError(
            f"{directory}: directory {directory.parent} does not exist; create it first",
            file=str(directory),
        )
    return directory


def run_fleet(
    manifest: str | os.PathLike[str] | Manifest,
    out: str | os.PathLike[str],
    *,
    workers: int = 2,
    scheduler: str | None = None,
    defaults: ItemOptions | None = None,
    drift_sigma: float = DEFAULT_SIGMA,
    drift_parameters: str = "joint",
    retry_errors: bool = False,
    plots: bool = True,
    progress: bool = False,
    on_record: Callable[[ItemRecord], None] | None = None,
) -> FleetResult:
    """Identify every manifest row on Dask; write the tables, the drift and the plots.

    Args:
        manifest: the manifest CSV (see :mod:`dynid.fleet.manifest`) or a checked one.
        out: output directory (created if its parent exists): ``results.csv``,
            ``results.parquet``, ``drift.csv``, ``drift_<robot>.png``, ``items/``.
        workers: worker processes of the local Dask cluster (one thread each).
        scheduler: address of a running Dask scheduler (``tcp://HOST:8786``) instead of a local
            cluster; its workers must have dynid and see the files under the same paths.
        defaults: options for the manifest's empty cells (default: ``identify_robot``'s).
        drift_sigma: K of the drift flag (a change beyond K combined standard errors).
        drift_parameters: ``"joint"`` (joint terms) or ``"all"`` (:mod:`dynid.fleet.drift`).
        retry_errors: identify the items whose previous attempt failed again (refused models
            and successes are kept).
        plots: write the per-robot figures.
        progress: a progress bar over the items on stderr (on a terminal only).
        on_record: called with each new record as it arrives (in completion order).

    Returns:
        The :class:`FleetResult`.

    Raises:
        InputError: a bad manifest, option or output directory (before any work).
    """
    t0 = time.perf_counter()
    if not (drift_sigma > 0):
        raise InputError(f"the drift threshold must be > 0 standard errors, not {drift_sigma}")
    if drift_parameters not in ("joint", "all"):
        raise InputError(f"drift parameters must be joint or all, not {drift_parameters!r}")
    if not isinstance(manifest, Manifest):
        manifest = read_manifest(manifest, defaults)
    directory = _output_directory(out)
    items_dir = directory / ITEMS
    items_dir.mkdir(parents=True, exist_ok=True)

    records = _done(manifest.items, items_dir, retry_errors)
    skipped = len(records)
    todo = [item for item in manifest.items if item.key not in records]
    bar = _Bar(len(manifest.items), skipped, progress)

    def keep(record: ItemRecord) -> None:
        record.write(items_dir)
        records[record.key] = record
        bar.update(record)
        if on_record is not None:
            on_record(record)

    try:
        if todo:
            with dask_client(workers, scheduler) as client:
                run_tasks(
                    client,
                    identify_item,
                    [(item,) for item in todo],
                    on_result=lambda i, record: keep(record),
                    on_error=lambda i, err: keep(error_record(todo[i], _worker_failed(err))),
                )
    finally:
        bar.close()

    ordered = tuple(records[item.key] for item in manifest.items)
    outputs = list(write_results(ordered, directory))
    drifts = detect_drift(ordered, drift_sigma, drift_parameters)
    outputs.append(write_drift(drifts, directory))
    if plots:
        outputs.extend(write_drift_plots(ordered, drifts, directory))
    return FleetResult(
        manifest=manifest,
        records=ordered,
        drifts=tuple(drifts),
        sigma=drift_sigma,
        computed=len(todo),
        skipped=skipped,
        outputs=tuple(outputs),
        seconds=time.perf_counter() - t0,
    )
