"""Convert the public UR10e dataset of Mamedov et al. into dynid inputs (a URDF and CSV logs).

The dataset is the GitHub repository ``shamilmamedov/dynamic_calibration`` (no licence stated, so
nothing of it is copied into this project: this script converts a checkout at run time). Its
``dataset_ur10e/*/*.csv`` files are headerless, one row per controller sample, with the columns
that its ``utils/data_processing/parseURData.m`` reads: time [s], q × 6 [rad], q̇ × 6 [rad/s],
motor current × 6 [A], target current × 6 [A], target moment × 6 [N·m] (the oldest runs stop
after the currents). Its ``UR10E_parameters.txt`` holds the drive gains ``drvGains`` [N·m/A] that
the authors estimated with a known 2.8 kg load; joint torque = current × drive gain, as in their
``estimate_dynamic_params.m``.

What the conversion writes into OUT_DIR:

* ``ur10e.urdf`` — the checkout's ``URe/urdf/ur10e.urdf`` with its ``package://ur_e_description/``
  mesh URIs made absolute paths into the checkout, so ``dynid view`` shows the arm while the
  checkout stays where it is (``--strip-meshes``: the ``<visual>`` and ``<collision>`` elements
  with meshes removed instead); nothing else is changed.
* ``<run>.csv`` per run — ``t, q_<joint>, tau_<joint>, i_<joint>, qd_<joint>`` with the URDF's
  joint names: ``t`` starts at 0 s, ``tau`` = current × drive gain [N·m], ``i`` the current [A]
  (``Log.current``) and ``qd`` the robot's own velocity [rad/s] (dynid ignores ``qd_``).
  Rows are those the authors' ``.m`` scripts name for the run (``main.m``,
  ``estimate_drive_gains.m``: MATLAB's 1-based, inclusive indices), else the whole run;
  malformed rows (wrong field count, non-finite or absurd values, time out of sequence) are
  dropped by keeping the longest clean block of rows, and reported.
* ``runs.json`` — per run: the source file, the rows kept, the rows dropped and why, the payload
  flag (``*load*`` runs carry a payload the URDF lacks: do not mix them with the others), the
  drive gains and the sampling statistics of :func:`sampling_stats`.

Run: ``python examples/ur10e_dataset.py CHECKOUT_DIR OUT_DIR [--strip-meshes] [--only RUN ...]``
(about 8 s for the 41 runs), then e.g. ``dynid identify --urdf OUT_DIR/ur10e.urdf
OUT_DIR/ur-20_02_10-30sec_12harm.csv --out x.urdf --validate
OUT_DIR/ur-20_01_17-ptp_10_points.csv --filter harris:12:4 --friction viscous+coulomb
--armature`` (joint 1 and the wrists are mostly friction: without ``--friction`` no rigid-body
model predicts them).
"""

from __future__ import annotations

import argparse
import collections
import json
import os
import re
import sys
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
from lxml import etree

__all__ = [
    "URDF_NAME",
    "DatasetError",
    "RunInfo",
    "author_row_ranges",
    "convert",
    "convert_run",
    "convert_urdf",
    "find_runs",
    "main",
    "read_drive_gains",
    "read_run",
    "sampling_stats",
    "urdf_joint_names",
]

URDF_NAME = "ur10e.urdf"
N_JOINTS = 6
# parseURData.m: t = column 1, q = 2:7, qd = 8:13, i = 14:19 (MATLAB, 1-based).
COL_T, COL_Q, COL_QD, COL_I = 0, slice(1, 7), slice(7, 13), slice(13, 19)
MIN_FIELDS = 19
GRID = 0.002  # [s] the UR controller's 500 Hz tick, on which the stamps lie
# Larger magnitudes are garbage (the misparsed packets of one run hold 1e154): |q| is at most 2π
# rad, currents and target moments are tens of A and N·m.
_ABSURD = 1e4
_MESH_PACKAGE = "package://ur_e_description/"
_INLINE_RANGE = re.compile(r"'([^'\n]+)\.csv'\s*;\s*idxs\s*=\s*\[\s*(\d+)\s*,\s*(\d+)\s*\]")


class DatasetError(Exception):
    """A checkout that lacks a file the conversion needs, or a file it cannot read."""


@dataclass
class RunInfo:
    """What was converted from one run.

    Attributes:
        name: the run (file stem), also the output file's stem.
        source: the dataset file, relative to the checkout.
        output: the CSV written.
        rows: first and last row used, 1-based and inclusive (the .m scripts' convention).
        rows_from: where the range comes from (``"main.m"``, ... or ``"whole run"``).
        total_rows: rows in the file.
        dropped: malformed rows left out, as ``"line N: reason"``.
        payload: the run carries a payload (its name contains ``load`` but not ``unload``).
        stats: :func:`sampling_stats` of the rows written.
    """

    name: str
    source: str
    output: str
    rows: tuple[int, int]
    rows_from: str
    total_rows: int
    dropped: list[str] = field(default_factory=list)
    payload: bool = False
    stats: dict[str, object] = field(default_factory=dict)


def read_drive_gains(checkout: Path) -> np.ndarray:
    """Drive gains [N·m/A] of the six joints: ``drvGains`` of ``UR10E_parameters.txt``.

    Raises:
        DatasetError: no such file, or no ``drvGains = [...]`` line with six numbers.
    """
    path = checkout / "UR10E_parameters.txt"
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as err:
        raise DatasetError(f"{path}: cannot read the drive gains ({err.strerror})") from None
    match = re.search(r"drvGains\s*=\s*\[([^\]]*)\]", text)
    gains = np.array(match.group(1).replace(",", " ").split(), dtype=float) if match else None
    if gains is None or gains.shape != (N_JOINTS,) or not np.all(gains > 0):
        raise DatasetError(f"{path}: no line 'drvGains = [g1 ... g6]' with six positive gains")
    return gains


def author_row_ranges(checkout: Path) -> dict[str, tuple[int, int, str]]:
    """Row ranges the authors' top-level ``.m`` scripts name, commented-out lines included.

    Two idioms occur: ``path = 'run.csv';  idxs = [a, b];`` on one line (``main.m``) and
    ``var = 'run.csv';`` followed by ``parseURData(var, a, b)`` (``estimate_drive_gains.m``).

    Returns:
        Run stem → (first row, last row, script name), rows 1-based and inclusive.
    """
    ranges: dict[str, tuple[int, int, str]] = {}
    for script in sorted(checkout.glob("*.m")):
        text = script.read_text(encoding="utf-8", errors="replace")
        for m in _INLINE_RANGE.finditer(text):
            ranges.setdefault(m.group(1), (int(m.group(2)), int(m.group(3)), script.name))
        names = dict(re.findall(r"(\w+)\s*=\s*'([^'\n]+)\.csv'", text))
        for m in re.finditer(r"parseURData\(\s*(\w+)\s*,\s*(\d+)\s*,\s*(\d+)\s*\)", text):
            if m.group(1) in names:
                stem = names[m.group(1)]
                ranges.setdefault(stem, (int(m.group(2)), int(m.group(3)), script.name))
    return ranges


def find_runs(checkout: Path) -> list[Path]:
    """The run files of the dataset, ``dataset_ur10e/*/*.csv``, sorted.

    Raises:
        DatasetError: no ``dataset_ur10e`` folder or no CSV in it.
    """
    root = checkout / "dataset_ur10e"
    runs = sorted(root.glob("*/*.csv"))
    if not runs:
        raise DatasetError(
            f"{root}: no run files (*/*.csv); pass a checkout of shamilmamedov/dynamic_calibration"
        )
    return runs


def read_run(path: Path) -> tuple[np.ndarray, int, int, list[str]]:
    """Read a headerless run file, keeping its longest block of well-formed rows.

    A row is well formed when it has the field count of most rows (at least 19), every value is a
    finite number below 1e4 in magnitude and its time stamp follows the previous row's by
    0–1 s. Dropping only whole leading or trailing blocks never joins samples across garbage.

    Returns:
        The rows kept (K, fields), the 0-based index of the first of them in the file, the
        file's row count and one ``"line N: reason"`` per row dropped.

    Raises:
        DatasetError: the file has no block of two well-formed rows.
    """
    lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    cells = [line.split(",") for line in lines]
    width = collections.Counter(len(c) for c in cells).most_common(1)[0][0]
    values = np.full((len(lines), max(width, MIN_FIELDS)), np.nan)
    reason: list[str | None] = [None] * len(lines)
    for k, row in enumerate(cells):
        if len(row) != width or width < MIN_FIELDS:
            reason[k] = f"{len(row)} fields instead of {max(width, MIN_FIELDS)}"
            continue
        try:
            values[k, :width] = [float(x) for x in row]
        except ValueError:
            reason[k] = "a field is not a number"
            continue
        if not np.all(np.isfinite(values[k, :width])):
            reason[k] = "a non-finite value"
        elif np.max(np.abs(values[k, 1:width])) > _ABSURD:
            reason[k] = f"a value beyond ±{_ABSURD:g}"
    good = np.array([r is None for r in reason])
    # A good row continues the block of the previous good row when its stamp follows it.
    t = values[:, COL_T]
    starts = []
    for k in range(len(lines)):
        if not good[k]:
            continue
        step = t[k] - t[k - 1] if k > 0 and good[k - 1] else None
        if step is None or not 0.0 < step <= 1.0:
            starts.append(k)
    blocks = []
    for s in starts:
        e = s + 1
        while e < len(lines) and good[e] and 0.0 < t[e] - t[e - 1] <= 1.0:
            e += 1
        blocks.append((e - s, s, e))
    if not blocks or max(blocks)[0] < 2:
        raise DatasetError(f"{path}: no two consecutive well-formed rows")
    _, lo, hi = max(blocks)
    dropped = []
    for k in [*range(lo), *range(hi, len(lines))]:
        why = reason[k] or "outside the longest block of rows with increasing time stamps"
        dropped.append(f"line {k + 1}: {why}")
    return values[lo:hi, :width], lo, len(lines), dropped


def sampling_stats(t: np.ndarray, q: np.ndarray | None = None) -> dict[str, object]:
    """Sampling statistics of stamps ``t`` [s] (and positions ``q`` (K, n) [rad]).

    Returns:
        ``samples``, ``duration`` [s], ``rate`` [Hz] (samples per second), ``median_step`` [s],
        ``min_step``/``max_step`` [s], ``jitter`` (standard deviation of the steps over their
        median), ``steps_ms`` (histogram of the steps in whole milliseconds), ``steps_grid``
        (histogram in units of the 2 ms controller tick), ``off_grid`` (steps that are not a
        whole number of ticks, to 0.1 ms) and, with ``q``, ``repeated_q`` (samples whose six
        positions all equal the previous sample's) and ``q_resolution`` [rad] (the smallest
        non-zero change of a position between samples: the precision the file was printed with).
    """
    t = np.asarray(t, dtype=float)
    step = np.diff(t)
    ticks = step / GRID
    ms = collections.Counter(int(v) for v in np.rint(step * 1e3))
    grid = collections.Counter(int(v) for v in np.rint(ticks))
    stats: dict[str, object] = {
        "samples": int(t.size),
        "duration": float(t[-1] - t[0]),
        "rate": float((t.size - 1) / (t[-1] - t[0])),
        "median_step": float(np.median(step)),
        "min_step": float(step.min()),
        "max_step": float(step.max()),
        "jitter": float(np.std(step) / np.median(step)),
        "steps_ms": {str(k): v for k, v in sorted(ms.items())},
        "steps_grid": {str(k): v for k, v in sorted(grid.items())},
        "off_grid": int(np.sum(np.abs(ticks - np.rint(ticks)) * GRID > 1e-4)),
    }
    if q is not None:
        stats["repeated_q"] = int(np.sum(np.all(q[1:] == q[:-1], axis=1)))
        change = np.abs(np.diff(q, axis=0))
        change = change[change > 1e-12]
        stats["q_resolution"] = float(change.min()) if change.size else 0.0
    return stats


def urdf_joint_names(urdf: Path) -> list[str]:
    """Names of the URDF's moving joints, in file order (the UR10e's six revolute joints)."""
    tree = etree.parse(str(urdf))
    return [
        j.get("name")
        for j in tree.getroot().iter("joint")
        if j.get("type") in ("revolute", "continuous", "prismatic")
    ]


def convert_urdf(checkout: Path, out: Path, *, strip_meshes: bool = False) -> Path:
    """Write the checkout's UR10e URDF to ``out`` with its meshes resolved or stripped.

    Only ``<mesh filename>`` attributes change (``package://ur_e_description/...`` → the absolute
    path of that file in the checkout); with ``strip_meshes``, or when a mesh file is missing,
    the ``<visual>``/``<collision>`` element holding the mesh is removed instead. Comments, the
    Gazebo and transmission elements and every number stay as they are.

    Raises:
        DatasetError: no ``URe/urdf/ur10e.urdf`` in the checkout.
    """
    source = checkout / "URe" / "urdf" / URDF_NAME
    if not source.is_file():
        raise DatasetError(f"{source}: no such file; pass a checkout of the dataset's repository")
    tree = etree.parse(str(source))
    package_root = (checkout / "URe").resolve()
    for mesh in list(tree.getroot().iter("mesh")):
        uri = mesh.get("filename", "")
        target = package_root / uri[len(_MESH_PACKAGE) :] if uri.startswith(_MESH_PACKAGE) else None
        if not strip_meshes and target is not None and target.is_file():
            mesh.set("filename", str(target))
            continue
        holder = mesh
        while holder is not None and holder.tag not in ("visual", "collision"):
            holder = holder.getparent()
        if holder is not None:
            holder.getparent().remove(holder)
    # lxml drops the line breaks between the comments before the root: keep that prolog verbatim.
    text = source.read_text(encoding="utf-8")
    start = re.search(r"<robot\b", text)
    prolog = text[: start.start()] if start else '<?xml version="1.0"?>\n'
    body = etree.tostring(tree.getroot(), encoding="unicode")
    _atomic_write(out, (prolog + body + "\n").encode("utf-8"))
    return out


def convert_run(
    path: Path,
    out: Path,
    joints: list[str],
    gains: np.ndarray,
    rows: tuple[int, int] | None = None,
) -> tuple[int, int, int, list[str], dict[str, object]]:
    """Write one run as a dynid CSV log (layout in the module docstring).

    Args:
        path: the run file of the dataset.
        out: the CSV to write.
        joints: the six joint names, in the dataset's column order.
        gains: drive gains [N·m/A] of those joints.
        rows: first and last row to use, 1-based and inclusive (file rows, before malformed
            rows are dropped); ``None``: the whole run.

    Returns:
        First and last row used (1-based, inclusive), the file's row count, the dropped rows and
        the sampling statistics of the rows written.

    Raises:
        DatasetError: a malformed file, or a range beyond its clean rows.
    """
    values, lo, total, dropped = read_run(path)
    first, last = (lo + 1, lo + len(values)) if rows is None else rows
    if first < lo + 1 or last > lo + len(values) or last - first < 1:
        raise DatasetError(
            f"{path}: rows {first}-{last} reach beyond its clean rows {lo + 1}-{lo + len(values)}"
        )
    block = values[first - 1 - lo : last - lo]
    t = block[:, COL_T] - block[0, COL_T]
    q, qd, cur = block[:, COL_Q], block[:, COL_QD], block[:, COL_I]
    tau = cur * gains
    header = ["t", *(f"{p}_{j}" for p in ("q", "tau", "i", "qd") for j in joints)]
    table = np.column_stack([t, q, tau, cur, qd])
    lines = [",".join(header)]
    lines += [",".join(f"{v:.10g}" for v in row) for row in table]
    _atomic_write(out, ("\n".join(lines) + "\n").encode())
    return first, last, total, dropped, sampling_stats(t, q)


def convert(
    checkout: Path,
    out_dir: Path,
    *,
    strip_meshes: bool = False,
    only: Sequence[str] | None = None,
) -> list[RunInfo]:
    """Convert a checkout of the dataset into ``out_dir`` (URDF, one CSV per run, runs.json).

    Args:
        checkout: a checkout of ``shamilmamedov/dynamic_calibration``.
        out_dir: where to write (created if needed; files of the same names are replaced).
        strip_meshes: remove mesh geometry from the URDF instead of resolving it.
        only: convert only the runs of these names (file stems); default all.

    Raises:
        DatasetError: a file the conversion needs is missing or malformed, or a name of
            ``only`` that is not a run.
    """
    checkout = Path(checkout)
    out_dir = Path(out_dir)
    runs = find_runs(checkout)
    if only is not None:
        unknown = sorted(set(only) - {p.stem for p in runs})
        if unknown:
            raise DatasetError(f"{checkout}: no run named {', '.join(unknown)} in dataset_ur10e")
        runs = [p for p in runs if p.stem in set(only)]
    gains = read_drive_gains(checkout)
    ranges = author_row_ranges(checkout)
    out_dir.mkdir(parents=True, exist_ok=True)
    urdf = convert_urdf(checkout, out_dir / URDF_NAME, strip_meshes=strip_meshes)
    joints = urdf_joint_names(urdf)
    if len(joints) != N_JOINTS:
        raise DatasetError(f"{urdf}: {len(joints)} moving joints, expected {N_JOINTS}")
    infos = []
    for path in runs:
        name = path.stem
        if name in ranges:
            a, b, script = ranges[name]
            rows, rows_from = (a, b), script
        else:
            rows, rows_from = None, "whole run"
        out = out_dir / f"{name}.csv"
        first, last, total, dropped, stats = convert_run(path, out, joints, gains, rows)
        lowered = name.lower()
        infos.append(
            RunInfo(
                name=name,
                source=str(path.relative_to(checkout)),
                output=str(out),
                rows=(first, last),
                rows_from=rows_from,
                total_rows=total,
                dropped=dropped,
                payload="load" in lowered and "unload" not in lowered,
                stats=stats,
            )
        )
    manifest = {
        "checkout": str(checkout.resolve()),
        "urdf": str(urdf),
        "joints": joints,
        "drive_gains": gains.tolist(),
        "columns": "t [s], q_ [rad], tau_ = i_ x drive gain [N·m], i_ [A], qd_ [rad/s]",
        "runs": [asdict(i) for i in infos],
    }
    _atomic_write(out_dir / "runs.json", json.dumps(manifest, indent=1).encode())
    return infos


def _atomic_write(path: Path, data: bytes) -> None:
    tmp = path.with_name(f".{path.name}.tmp{os.getpid()}")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)


def main(argv: list[str] | None = None) -> int:
    """Command line: ``ur10e_dataset.py CHECKOUT_DIR OUT_DIR [--strip-meshes] [--only RUN ...]``."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkout", type=Path, help="checkout of shamilmamedov/dynamic_calibration")
    parser.add_argument("out_dir", type=Path, help="directory to write the URDF and logs into")
    parser.add_argument(
        "--strip-meshes", action="store_true", help="remove mesh geometry instead of resolving it"
    )
    parser.add_argument("--only", nargs="+", metavar="RUN", help="convert only these runs (stems)")
    args = parser.parse_args(argv)
    try:
        infos = convert(args.checkout, args.out_dir, strip_meshes=args.strip_meshes, only=args.only)
    except (DatasetError, OSError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    for info in infos:
        s = info.stats
        note = f"; dropped {len(info.dropped)} malformed rows" if info.dropped else ""
        load = " [payload]" if info.payload else ""
        print(
            f"{info.name}.csv: rows {info.rows[0]}-{info.rows[1]} of {info.total_rows} "
            f"({info.rows_from}), {s['samples']} samples, {s['duration']:.1f} s, "
            f"{s['rate']:.1f} Hz{note}{load}"
        )
    print(f"wrote {args.out_dir / URDF_NAME}, {len(infos)} logs and runs.json")
    return 0


if __name__ == "__main__":
    sys.exit(main())
