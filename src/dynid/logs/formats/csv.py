"""CSV logs (the layout of :mod:`dynid.logs._columns`): one header row, one sample per row.

Columns: ``t`` [s]; for every joint ``q_<joint>`` [rad] and ``tau_<joint>`` [N·m]; optional
``dq_<joint>`` [rad/s], ``ddq_<joint>`` [rad/s²], ``qtrue_<joint>``, ``tautrue_<joint>``; other
columns are ignored (they may hold text). The delimiter is taken from the header: comma,
semicolon, tab or runs of blanks. With a semicolon, tab or blank delimiter, decimal commas
(``1,25``) are accepted when no value of the file uses a decimal point. Blank lines and lines
starting with ``#`` are skipped; a ``#`` in front of the header itself (numpy's ``savetxt``
default) is allowed. Other column names are read through a column mapping
(:attr:`dynid.logs.ReaderOptions.columns`).

Files over :data:`FAST_PARSE_BYTES` are parsed by pyarrow's multi-threaded reader when it is
installed (the ``fast-csv`` extra: ``pip install "dynid[fast-csv]"``), else line by line like
the others (several times slower; the log's notes say so).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from types import ModuleType

import numpy as np

from dynid._util.io import atomic_path
from dynid.exceptions import LogFormatError
from dynid.logs._checks import check_finite, check_increasing
from dynid.logs._columns import PREFIXES, ColumnPlan, clean_name, plan_columns, time_names
from dynid.logs.base import Log
from dynid.logs.formats.base import LogFormat
from dynid.logs.options import ReaderOptions

__all__ = [
    "CSV",
    "FAST_PARSE_BYTES",
    "format_rows",
    "header_names",
    "read_csv",
    "text_blocks",
    "write_csv",
]

_DELIMITER_NAMES = {",": "comma", ";": "semicolon", "\t": "tab", None: "whitespace"}


def decode_text(raw: bytes, source: str, what: str = "CSV log") -> str:
    """Bytes of a text file → str (UTF-8, else Latin-1); refuse empty files and binary content.

    Raises:
        LogFormatError: empty file, NUL bytes or more than 1 % control bytes.
    """
    if not raw.strip():
        size = "0 bytes" if not raw else "only blanks"
        raise LogFormatError(f"{source}: empty file ({size}); expected a {what}", file=source)
    head = raw[:65536]
    controls = sum(head.count(bytes([c])) for c in range(32) if c not in (9, 10, 12, 13))
    if b"\x00" in head or controls > len(head) // 100:
        raise LogFormatError(
            f"{source}: binary content, not a {what} (nor NPZ, ROS bag or MCAP)", file=source
        )
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        # Text without NUL or control bytes that is not UTF-8: an 8-bit export (Windows tools
        # write units such as "°" or "µ" in Latin-1); Latin-1 decodes any byte.
        return raw.decode("latin-1")


def _split(line: str, delimiter: str | None) -> list[str]:
    return line.split() if delimiter is None else line.split(delimiter)


def _is_number(cell: str) -> bool:
    try:
        float(cell.strip().strip("\"'"))
    except ValueError:
        return False
    return True


def _find_header(lines: list[str], source: str, times: Sequence[str]) -> int:
    """Index of the header line; a ``#`` line counts only if it names the time column."""
    for i, line in enumerate(lines):
        text = line.strip()
        if not text:
            continue
        if text.startswith("#"):
            candidate = text.lstrip("#").strip()
            cells = [clean_name(c) for c in _split(candidate, _detect_delimiter(candidate))]
            if any(c.lower() in times for c in cells):
                lines[i] = candidate
                return i
            continue
        cells = _split(text, _detect_delimiter(text))
        if all(_is_number(c) for c in cells):
            raise LogFormatError(
                f"{source}: line {i + 1} holds numbers but no header came before it; the first "
                "row must name the columns (t, q_<joint>, ..., tau_<joint>, ...)",
                file=source,
                row=0,
            )
        return i
    raise LogFormatError(f"{source}: no header row (only comments)", file=source)


def header_names(head: bytes) -> list[str]:
    """The cleaned column names of the first line of ``head`` that is not blank nor a comment.

    For detection: any bytes are accepted (an empty list when there is no such line).
    """
    text = head.decode("utf-8", errors="replace")
    for line in text.splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            return [clean_name(c) for c in _split(line, _detect_delimiter(line))]
    return []


def _detect_delimiter(header: str) -> str | None:
    counts = {d: header.count(d) for d in (",", ";", "\t")}
    best = max(counts, key=counts.__getitem__)
    return best if counts[best] else None


def _locate_bad_value(
    data: list[str],
    line_no: list[int],
    delimiter: str | None,
    used: list[int],
    names: list[str],
    source: str,
) -> LogFormatError | None:
    """Find the first cell that does not parse, to name its line and column."""
    need = max(used) + 1
    for k, line in enumerate(data):
        cells = _split(line, delimiter)
        if len(cells) < need:
            return LogFormatError(
                f"{source}: line {line_no[k]} has {len(cells)} fields, but column "
                f"{names[need - 1]} is field {need} (header has {len(names)})",
                file=source,
                row=k,
            )
        for c in used:
            cell = cells[c].strip().strip("\"'").strip()
            try:
                float(cell)
            except ValueError:
                what = "empty value" if not cell else f"{cell!r} is not a number"
                return LogFormatError(
                    f"{source}: line {line_no[k]}, column {names[c]}: {what}",
                    file=source,
                    column=names[c],
                    row=k,
                )
    return None


#: Files larger than this are parsed by pyarrow's multi-threaded CSV reader (its ~0.5 s import
#: pays off from a few hundred thousand numbers; numpy parses ~1 µs per 17-digit value).
FAST_PARSE_BYTES = 16 << 20


def _clean_stream(path: Path) -> int | None:
    """Data lines of a file that the fast reader may take (see :func:`_parse_large`), or None.

    The file is scanned in blocks, never held whole: no ``#``, quote, carriage return or blank
    line anywhere.
    """
    lines, tail = 0, b""
    with open(path, "rb") as fh:
        while block := fh.read(1 << 24):
            chunk = tail + block
            if b"#" in chunk or b'"' in chunk or b"\r" in chunk or b"\n\n" in chunk:
                return None
            lines += block.count(b"\n")
            tail = chunk[-1:]
    return lines - (0 if tail == b"\n" else -1) - 1  # lines after the header


def _pyarrow() -> tuple[ModuleType, ModuleType] | None:
    """``pyarrow`` and ``pyarrow.csv`` (the ``fast-csv`` extra), or None if not installed."""
    try:
        import pyarrow as pa
        import pyarrow.csv as pacsv
    except ImportError:
        return None
    return pa, pacsv


def _parse_large(
    arrow: tuple[ModuleType, ModuleType],
    path: Path,
    n_columns: int,
    rows: int,
    targets: dict[int, np.ndarray],
) -> bool:
    """Fill ``targets`` from a large, clean comma-separated file; False if it cannot be trusted.

    ``arrow`` is :func:`_pyarrow`'s pair of modules. ``targets`` maps a file column to a (rows,)
    float array (a column view of a field's matrix). The header must be the first line. False
    whenever the fast reader cannot be trusted to give what the line-by-line parse would (text,
    ragged rows): the caller then parses line by line, which also names any bad cell. The file
    is streamed in blocks into arrays allocated once, never decoded into Python strings (which
    for a 20-minute, 1 kHz log took ~1.2 GB) nor held whole as a table.
    """
    pa, pacsv = arrow
    names = [f"c{i}" for i in range(n_columns)]
    wanted = sorted(targets)
    filled = 0
    try:
        reader = pacsv.open_csv(
            path,
            read_options=pacsv.ReadOptions(skip_rows=1, column_names=names, block_size=1 << 24),
            parse_options=pacsv.ParseOptions(delimiter=","),
            convert_options=pacsv.ConvertOptions(
                column_types=dict.fromkeys(names, pa.float64()),
                include_columns=[names[c] for c in wanted],
            ),
        )
        for batch in reader:
            k = batch.num_rows
            if filled + k > rows:
                return False
            for i, c in enumerate(wanted):
                column = batch.column(i)
                if column.null_count:
                    return False
                # The data buffer itself: Array.to_numpy would import pandas (~0.4 s).
                data = np.frombuffer(column.buffers()[1], dtype=np.float64)
                targets[c][filled : filled + k] = data[column.offset : column.offset + k]
            filled += k
    except (pa.ArrowInvalid, pa.ArrowTypeError, ValueError, OSError):
        return False
    finally:
        pa.default_memory_pool().release_unused()
    return filled == rows and rows > 0


def _read_large(
    arrow: tuple[ModuleType, ModuleType],
    path: Path,
    source: str,
    columns: Mapping[str, str],
    motion_only: bool = False,
) -> Log | None:
    """A large CSV log read without decoding it line by line (see :func:`_parse_large`)."""
    with open(path, "rb") as fh:
        head = decode_text(fh.read(65536), source).splitlines()[:2]
    if len(head) < 2 or not head[0].strip() or _detect_delimiter(head[0]) != ",":
        return None
    if _find_header(list(head), source, time_names(columns)) != 0:
        return None
    rows = _clean_stream(path)
    if rows is None:
        return None
    plan = plan_columns(_split(head[0].strip(), ","), source, columns, motion_only=motion_only)
    fields = {fld: np.empty((rows, len(idx))) for fld, idx in plan.fields.items()}
    t = np.empty(rows)
    targets = {plan.time: t}
    for fld, idx in plan.fields.items():
        targets.update({c: fields[fld][:, j] for j, c in enumerate(idx)})
    if not _parse_large(arrow, path, len(plan.names), rows, targets):
        return None
    return _assemble((t, fields), plan, source, lambda k: f"line {k + 2}", ",", False)


def _assemble(
    values: np.ndarray | tuple[np.ndarray, dict[str, np.ndarray]],
    plan: ColumnPlan,
    source: str,
    where: Callable[[int], str],
    delimiter: str | None,
    decimal_comma: bool,
    notes: Sequence[str] = (),
) -> Log:
    """The :class:`Log` of parsed values, checked; ``notes`` precede the plan's.

    ``values`` is (K, the plan's used columns), or the time column and the field matrices.
    """
    used = plan.used
    if isinstance(values, tuple):
        t, fields = values
    else:
        col = {c: j for j, c in enumerate(used)}
        t = values[:, col[plan.time]]
        fields = {fld: values[:, [col[c] for c in idx]] for fld, idx in plan.fields.items()}
    for fld, idx in plan.fields.items():
        check_finite(fields[fld], [plan.names[c] for c in idx], source, where)
    check_finite(t[:, None], [plan.names[plan.time]], source, where)
    check_increasing(t, source, where, column=plan.names[plan.time])
    meta = {
        "format": "csv",
        "delimiter": _DELIMITER_NAMES[delimiter],
        "decimal_comma": decimal_comma,
        "ignored_columns": list(plan.ignored),
        "notes": [*notes, *plan.notes],
    }
    motion = "tau" not in fields and "current" not in fields
    return Log(t=t, joint_names=plan.joints, source=source, meta=meta, motion_only=motion, **fields)


def read_csv(path: str | os.PathLike[str], options: ReaderOptions | None = None) -> Log:
    """Read a CSV log (layout in the module docstring).

    Args:
        path: the ``.csv`` (or ``.tsv``, ``.txt``) file. It is only read.
        options: its ``columns`` mapping, for files that name their columns otherwise, and
            ``motion_only`` for a log of positions alone.

    Returns:
        The :class:`Log`; ``meta`` holds ``format``, ``delimiter``, ``decimal_comma``,
        ``ignored_columns`` and ``notes``. Error rows (``InputError.row``) are 0-based sample
        indices; messages give the file's line numbers.

    Raises:
        LogFormatError: empty or binary file, no header, missing time/position/torque columns
            (or columns the mapping names), text in a number, NaN/Inf, time stamps that repeat
            or go back.
        JointMismatchError: a duplicated column.
    """
    path = Path(path)
    source = str(path)
    options = options or ReaderOptions()
    columns, motion_only = options.columns, options.motion_only
    notes: list[str] = []
    try:
        size = path.stat().st_size
        arrow = _pyarrow() if size >= FAST_PARSE_BYTES else None
        large = None if arrow is None else _read_large(arrow, path, source, columns, motion_only)
        if large is not None:
            return large
        if size >= FAST_PARSE_BYTES and arrow is None:
            notes.append(
                f"{source}: {size / 1e6:.0f} MB parsed line by line; pip install "
                '"dynid[fast-csv]" (pyarrow) parses large CSV logs several times faster'
            )
        raw = path.read_bytes()
    except FileNotFoundError:
        raise LogFormatError(f"{source}: no such file", file=source) from None
    except OSError as err:
        raise LogFormatError(f"{source}: cannot read ({err.strerror})", file=source) from None
    lines = decode_text(raw, source).splitlines()
    h = _find_header(lines, source, time_names(columns))
    delimiter = _detect_delimiter(lines[h])
    plan = plan_columns(
        _split(lines[h].strip(), delimiter), source, columns, motion_only=motion_only
    )
    data: list[str] = []
    line_no: list[int] = []
    for i in range(h + 1, len(lines)):
        text = lines[i].strip()
        if text and not text.startswith("#"):
            data.append(text)
            line_no.append(i + 1)
    if not data:
        raise LogFormatError(f"{source}: a header but no data rows", file=source)
    decimal_comma = False
    if delimiter != "," and not any("." in line for line in data):
        decimal_comma = any("," in line for line in data)
        if decimal_comma:
            data = [line.replace(",", ".") for line in data]
    used = plan.used
    try:
        values = np.loadtxt(
            data,
            delimiter=delimiter,
            usecols=used,
            ndmin=2,
            comments=None,
            quotechar='"',
            dtype=float,
        )
    except ValueError as err:
        located = _locate_bad_value(data, line_no, delimiter, used, plan.names, source)
        if located is not None:
            raise located from None
        raise LogFormatError(f"{source}: cannot parse the numbers ({err})", file=source) from None

    def where(k: int) -> str:
        return f"line {line_no[k]}"

    return _assemble(values, plan, source, where, delimiter, decimal_comma, notes)


#: Rows formatted at a time by :func:`text_blocks` (a block's text stays a few MB).
_BLOCK_ROWS = 4096


def text_blocks(values: np.ndarray, delimiter: str = ",") -> Iterator[bytes]:
    """The text of a 2-D float array, ``numpy.savetxt(fmt="%.17g")``'s, in blocks of rows.

    17 significant digits read back as the very same doubles. Python formats each value (one
    ``%`` per block of rows): a 20 s simulated arm4 log (500 000 values) takes ~0.17 s on a
    2-core machine, and ``dynid simulate`` of it runs at ~33× real time, above its goal of 20×
    (``benchmarks/simulate.py``; a vectorised formatter saved ~0.12 s of it for 275 lines).
    """
    values = np.asarray(values, dtype=float)
    if values.ndim != 2:
        raise ValueError(f"values must be 2-D, got shape {values.shape}")
    line = delimiter.join(["%.17g"] * values.shape[1]) + "\n"
    for start in range(0, values.shape[0], _BLOCK_ROWS):
        block = values[start : start + _BLOCK_ROWS]
        yield ((line * block.shape[0]) % tuple(block.ravel().tolist())).encode("ascii")


def format_rows(values: np.ndarray, delimiter: str = ",") -> bytes:
    """Rows of a 2-D float array as text, as ``numpy.savetxt(..., fmt="%.17g")`` writes them."""
    return b"".join(text_blocks(values, delimiter))


def write_csv(log: Log, path: str | os.PathLike[str]) -> Path:
    """Write ``log`` as a comma-separated CSV file, atomically, with 17 significant digits.

    The text is that of ``numpy.savetxt(fmt="%.17g")`` (:func:`text_blocks`); every value reads
    back exactly.

    Returns:
        The path written.
    """
    path = Path(path)
    header = ["t"]
    blocks = [log.t[:, None]]
    for fld, prefix in PREFIXES.items():
        value = getattr(log, fld)
        if value is not None:
            header += [prefix + j for j in log.joint_names]
            blocks.append(value)
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        fh.write(",".join(header).encode("utf-8") + b"\n")
        fh.writelines(text_blocks(np.hstack(blocks)))
    return path


def _is_file(path: Path, head: bytes) -> bool:
    # Any file is tried as CSV (the last format detection tries): the reader refuses binary
    # content with a message naming the file.
    return not path.is_dir()


CSV = LogFormat(
    name="csv",
    description="CSV text",
    read=read_csv,
    write=write_csv,
    suffixes=(".csv",),
    sniff=_is_file,
    options=("columns",),
)
