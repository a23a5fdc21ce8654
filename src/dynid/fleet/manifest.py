"""The fleet manifest: one identification per row, checked before any work is scheduled.

A manifest is a CSV file with the header ``robot,urdf,log,date`` and optional columns:

- ``validate``: held-out logs of that item (the identified model predicts their torques);
- per-row options of :func:`dynid.workflow.identify.identify_robot`: ``friction``, ``armature``,
  ``filter``, ``method`` (or ``estimator``), ``max_gap``; an empty cell takes the run's default.

``log`` and ``validate`` may list several files separated by ``;``. Paths are relative to the
manifest's directory; ``urdf`` may also be a bundled or example-robot-data name (``arm4``,
``ur5``). ``date`` is an ISO date or date-time (``2026-03-01``, ``2026-03-01T08:30``; one with a
time zone is converted to UTC).

Every problem (a missing column, an unknown column, a missing file, a bad date or option value,
a repeated row) is an :class:`~dynid.exceptions.InputError` naming the manifest, the row (its
line in the file) and the column.
"""

from __future__ import annotations

import csv
import datetime as _dt
import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path

from dynid._version import __version__
from dynid.exceptions import InputError
from dynid.filters.spec import parse_filter
from dynid.logs.options import LogOptions

__all__ = [
    "FRICTION_CHOICES",
    "METHOD_CHOICES",
    "OPTIONAL_COLUMNS",
    "OPTION_COLUMNS",
    "REQUIRED_COLUMNS",
    "FleetItem",
    "ItemOptions",
    "Manifest",
    "read_manifest",
]

REQUIRED_COLUMNS = ("robot", "urdf", "log", "date")
#: Per-row options, as :func:`dynid.workflow.identify.identify_robot` names them.
OPTION_COLUMNS = ("friction", "armature", "filter", "method", "estimator", "max_gap")
OPTIONAL_COLUMNS = ("validate", *OPTION_COLUMNS)
FRICTION_CHOICES = ("auto", "none", "viscous", "coulomb", "viscous+coulomb")
METHOD_CHOICES = ("consistent", "ols", "wls")
#: Model files a ``urdf`` cell may name (anything else without a path is a robot name).
_MODEL_SUFFIXES = (".urdf", ".xml", ".mjcf")
_TRUE = ("true", "yes", "1")
_FALSE = ("false", "no", "0")


@dataclass(frozen=True)
class ItemOptions:
    """Options of one identification (see :func:`dynid.workflow.identify.identify_robot`).

    Attributes:
        friction: ``"auto"`` or a fixed friction model for every joint.
        armature: ``None`` (chosen with the friction), or fixed on/off.
        filter: ``"auto"`` or a filter spec (``"harris:80:4"``, ``"butterworth:HZ"``, ...).
        method: the least-squares method, ``"consistent"``, ``"ols"`` or ``"wls"`` (the
            ``method`` cell, or ``estimator``, its other name).
        max_gap: steps longer than this many sampling periods split a log (``None``: decided
            from the motion).
    """

    friction: str = "auto"
    armature: bool | None = None
    filter: str = "auto"
    method: str = "consistent"
    max_gap: float | None = None

    def as_dict(self) -> dict[str, str | bool | float | None]:
        """The options as plain values (JSON-able, e.g. for the item's key)."""
        return {
            "friction": self.friction,
            "armature": self.armature,
            "filter": self.filter,
            "method": self.method,
            "max_gap": self.max_gap,
        }

    @property
    def terms(self) -> str:
        """The joint terms of ``friction`` and ``armature`` (``"auto"``: chosen from the data)."""
        if self.friction == "auto" and self.armature is None:
            return "auto"
        friction = [] if self.friction in ("auto", "none") else [self.friction]
        return "+".join([*(["armature"] if self.armature else []), *friction]) or "none"

    def identify_options(self) -> dict[str, str | LogOptions]:
        """The keyword arguments of ``identify_robot``."""
        return {
            "terms": self.terms,
            "filter": self.filter,
            "method": self.method,
            "inputs": LogOptions(max_gap=self.max_gap),
        }


@dataclass(frozen=True)
class FleetItem:
    """One row of the manifest: one identification.

    Attributes:
        index: position in the manifest (0-based, data rows only); tables keep this order.
        line: the row's line in the manifest file (the header is line 1), for messages.
        robot: the robot's name (an arm of the fleet; drift is tracked per robot).
        urdf: the model: an absolute file path, or a bundled / example-robot-data name.
        logs: training logs, absolute paths.
        log: the ``log`` cell as written in the manifest (the results' ``log`` column).
        date: when the logs were recorded.
        validate: held-out logs, absolute paths.
        options: the identification's options.
        key: identifies the item's result file: a digest of everything the result depends on
            (the row, the options, each input file's size and modification time, dynid's
            version), so an edited row or a replaced log is identified again.
    """

    index: int
    line: int
    robot: str
    urdf: str
    logs: tuple[str, ...]
    log: str
    date: _dt.datetime
    validate: tuple[str, ...] = ()
    options: ItemOptions = field(default_factory=ItemOptions)
    key: str = ""

    @property
    def date_text(self) -> str:
        """The date in ISO form (a date alone when the time is midnight)."""
        if self.date.time() == _dt.time(0, 0) and self.date.tzinfo is None:
            return self.date.date().isoformat()
        return self.date.isoformat()


@dataclass(frozen=True)
class Manifest:
    """A checked manifest.

    Attributes:
        path: the manifest file.
        items: its rows, in file order.
    """

    path: Path
    items: tuple[FleetItem, ...]

    @property
    def robots(self) -> tuple[str, ...]:
        """The robots, in order of first appearance."""
        return tuple(dict.fromkeys(i.robot for i in self.items))


def _where(path: Path, line: int, column: str | None = None) -> str:
    return f"{path}: row {line}" + (f", column {column}" if column else "")


def _files(cell: str, base: Path, path: Path, line: int, column: str) -> tuple[str, ...]:
    parts = [p.strip() for p in cell.split(";") if p.strip()]
    out = []
    for part in parts:
        file = Path(part) if Path(part).is_absolute() else base / part
        if not file.exists():
            raise InputError(
                f"{_where(path, line, column)}: no such file {part} (paths are relative to the "
                "manifest's directory)",
                file=str(path),
                row=line,
                column=column,
            )
        out.append(str(file.resolve()))
    return tuple(out)


def _model(cell: str, base: Path, path: Path, line: int) -> str:
    file = Path(cell) if Path(cell).is_absolute() else base / cell
    if file.exists():
        return str(file.resolve())
    looks_like_file = "/" in cell or os.sep in cell or Path(cell).suffix.lower() in _MODEL_SUFFIXES
    if looks_like_file:
        raise InputError(
            f"{_where(path, line, 'urdf')}: no such file {cell} (paths are relative to the "
            "manifest's directory)",
            file=str(path),
            row=line,
            column="urdf",
        )
    return cell  # a bundled or example-robot-data name, checked when loaded


def _date(cell: str, path: Path, line: int) -> _dt.datetime:
    try:
        value = _dt.datetime.fromisoformat(cell)
    except ValueError:
        raise InputError(
            f"{_where(path, line, 'date')}: {cell!r} is not an ISO date (e.g. 2026-03-01 or "
            "2026-03-01T08:30)",
            file=str(path),
            row=line,
            column="date",
        ) from None
    if value.tzinfo is not None:  # one time line for the drift's ordering
        value = value.astimezone(_dt.timezone.utc).replace(tzinfo=None)
    return value


def _options(row: Mapping[str, str], defaults: ItemOptions, path: Path, line: int) -> ItemOptions:
    def cell(name: str) -> str:
        return (row.get(name) or "").strip()

    def bad(name: str, text: str, what: str) -> InputError:
        return InputError(
            f"{_where(path, line, name)}: {text!r} {what}", file=str(path), row=line, column=name
        )

    friction = cell("friction") or defaults.friction
    if friction != "auto" and friction not in FRICTION_CHOICES:
        raise bad("friction", friction, f"is not one of {', '.join(FRICTION_CHOICES)}")
    named = "method" if cell("method") else "estimator"
    method = cell(named) or defaults.method
    if method not in METHOD_CHOICES:
        raise bad(named, method, f"is not one of {', '.join(METHOD_CHOICES)}")
    armature = defaults.armature
    text = cell("armature").lower()
    if text:
        if text in _TRUE:
            armature = True
        elif text in _FALSE:
            armature = False
        else:
            raise bad("armature", text, "is not true or false")
    max_gap = defaults.max_gap
    text = cell("max_gap")
    if text:
        try:
            max_gap = float(text)
        except ValueError:
            raise bad("max_gap", text, "is not a number") from None
        if not max_gap > 1.0 or max_gap == float("inf"):
            raise bad("max_gap", text, "must be a number of sampling periods above 1")
    spec = cell("filter") or defaults.filter
    if spec != "auto":
        try:
            parse_filter(spec, dt=1e-3)
        except InputError as err:
            raise bad("filter", spec, f"is not a filter spec ({err})") from None
    return ItemOptions(
        friction=friction, armature=armature, filter=spec, method=method, max_gap=max_gap
    )


def _stat(file: str) -> tuple[int, int]:
    st = os.stat(file)
    return st.st_size, st.st_mtime_ns


def _key(item: FleetItem) -> str:
    files = [f for f in (item.urdf, *item.logs, *item.validate) if os.path.exists(f)]
    content = {
        "robot": item.robot,
        "urdf": item.urdf,
        "logs": item.logs,
        "validate": item.validate,
        "date": item.date.isoformat(),
        "options": item.options.as_dict(),
        "files": {f: _stat(f) for f in files},
        "dynid": __version__,
    }
    digest = hashlib.sha256(json.dumps(content, sort_keys=True).encode()).hexdigest()[:16]
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in item.robot)
    return f"{safe}_{item.date.strftime('%Y%m%dT%H%M%S')}_{digest}"


def read_manifest(path: str | os.PathLike[str], defaults: ItemOptions | None = None) -> Manifest:
    """Read and check a fleet manifest (see the module).

    Args:
        path: the manifest CSV.
        defaults: options for cells left empty (and for columns the manifest lacks).

    Returns:
        The :class:`Manifest`, rows in file order.

    Raises:
        InputError: a missing or unknown column, an empty manifest, a missing file, a bad date
            or option, a row repeated; the message names the file, row and column.
    """
    path = Path(path)
    defaults = ItemOptions() if defaults is None else defaults
    if not path.is_file():
        raise InputError(f"{path}: no such manifest file", file=str(path))
    base = path.resolve().parent
    try:
        with path.open(newline="", encoding="utf-8-sig") as handle:
            reader = csv.DictReader(handle)
            header = [h.strip() for h in (reader.fieldnames or [])]
            reader.fieldnames = header
            rows = [(reader.line_num, row) for row in reader]
    except (UnicodeDecodeError, csv.Error) as err:
        raise InputError(f"{path}: not a CSV manifest ({err})", file=str(path)) from None
    missing = [c for c in REQUIRED_COLUMNS if c not in header]
    if missing:
        raise InputError(
            f"{path}: column {missing[0]} missing (found: {', '.join(header) or 'nothing'}; a "
            f"manifest needs {', '.join(REQUIRED_COLUMNS)})",
            file=str(path),
            column=missing[0],
        )
    unknown = [c for c in header if c not in (*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS)]
    if unknown:
        raise InputError(
            f"{path}: unknown column {unknown[0]!r} (known: "
            f"{', '.join((*REQUIRED_COLUMNS, *OPTIONAL_COLUMNS))})",
            file=str(path),
            column=unknown[0],
        )
    items: list[FleetItem] = []
    seen: dict[str, int] = {}
    for line, row in rows:
        if row.get(None):
            raise InputError(
                f"{_where(path, line)}: more cells than columns", file=str(path), row=line
            )
        values = {k: (v or "").strip() for k, v in row.items() if k is not None}
        if not any(values.values()):
            continue  # a blank line
        for column in REQUIRED_COLUMNS:
            if not values.get(column):
                raise InputError(
                    f"{_where(path, line, column)}: empty cell",
                    file=str(path),
                    row=line,
                    column=column,
                )
        item = FleetItem(
            index=len(items),
            line=line,
            robot=values["robot"],
            urdf=_model(values["urdf"], base, path, line),
            logs=_files(values["log"], base, path, line, "log"),
            log=values["log"],
            date=_date(values["date"], path, line),
            validate=_files(values.get("validate", ""), base, path, line, "validate"),
            options=_options(values, defaults, path, line),
        )
        if not item.logs:
            raise InputError(
                f"{_where(path, line, 'log')}: no log file", file=str(path), row=line, column="log"
            )
        key = _key(item)
        if key in seen:
            raise InputError(
                f"{_where(path, line)}: repeats row {seen[key]} (same robot, date, logs and "
                "options)",
                file=str(path),
                row=line,
            )
        seen[key] = line
        items.append(_with_key(item, key))
    if not items:
        raise InputError(f"{path}: the manifest has no rows", file=str(path))
    return Manifest(path=path, items=tuple(items))


def _with_key(item: FleetItem, key: str) -> FleetItem:
    return replace(item, key=key)
