"""ROS bags: ``sensor_msgs/JointState`` messages read with the pure-Python ``rosbags`` package.

Reads ROS 2 bags (a directory with ``metadata.yaml``, or a bare ``.db3`` / ``.mcap`` file; sqlite3
and MCAP storage) and ROS 1 ``.bag`` files through :class:`rosbags.highlevel.AnyReader`.
``rosbags`` is the ``ros`` extra (``pip install "dynid[ros]"``), imported when a bag is read or
written (its import takes ~0.1 s).

What the reader does with each message (every choice is recorded in ``Log.notes``):

* Joints are matched **by name in every message**, so the order may change between messages.
  Without ``joints=``, the joints are those of the most frequent name set on the topic (a second
  publisher on the same topic, e.g. a gripper, is then ignored and reported).
* A message without positions or without efforts (empty arrays, which JointState allows) carries no
  sample: it is **skipped** and counted; the timing step then sees a longer step there (a gap if it
  exceeds ``max_gap``). Arrays whose length differs from the names are an error.
* Velocities are kept (``Log.dq``) only if every kept message has them; otherwise dropped.
* ``effort`` is the joint torque [N·m] by default; with ``effort="current"`` it is the motor
  current [A] (``Log.current``; drives without torque sensors publish that), which needs drive
  gains before identification (:func:`dynid.logs.apply_drive_gains`).
* Time: ``header.stamp`` of each message; if any stamp is zero (publishers that do not stamp), the
  bag's receive time is used for all messages. ``t`` starts at 0 s; the absolute start is
  ``meta["t0_ns"]`` [ns] (float seconds since 1970 could not hold nanoseconds).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import struct
import tempfile
from collections import Counter
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from types import ModuleType
from typing import TYPE_CHECKING, Literal, cast

import numpy as np

from dynid.exceptions import DynidError, InputError, JointMismatchError, LogFormatError
from dynid.logs._checks import check_finite, check_increasing
from dynid.logs.base import Log
from dynid.logs.formats.base import LogFormat, import_extra
from dynid.logs.options import EFFORTS, Effort, ReaderOptions, Stamps

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection
    from rosbags.typesys.stores.ros2_humble import sensor_msgs__msg__JointState as JointState

__all__ = ["JOINT_STATE", "ROS1", "ROS2", "read_rosbag", "write_rosbag"]

JOINT_STATE = "sensor_msgs/msg/JointState"

# A message's position, velocity or effort array: a tuple from the fast decoder, a numpy array
# from rosbags.
Values = Sequence[float] | np.ndarray
# header stamp [ns], bag time [ns], joint names, positions, velocities, efforts
Row = tuple[int, int, tuple[str, ...], Values, Values, Values]
_U32 = struct.Struct("<I")
_STAMP2 = struct.Struct("<iI")
_STAMP1 = struct.Struct("<III")
_MAGIC = {b"#ROSBAG": ".bag", b"\x89MCAP": ".mcap", b"SQLite format 3\x00": ".db3"}


def _rosbags(module: str, source: str) -> ModuleType:
    """A module of ``rosbags`` (the ``ros`` extra), or a one-line error naming the extra."""
    return import_extra(f"rosbags.{module}", "ros", f"{source}: ROS bags need rosbags")


def _magic(path: Path) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(16)


@contextlib.contextmanager
def _open(path: Path, source: str) -> Iterator[AnyReader]:
    """Open ``path`` with AnyReader, turning any failure into a one-line LogFormatError."""
    highlevel = _rosbags("highlevel", source)
    typesys = _rosbags("typesys", source)
    with contextlib.ExitStack() as stack:
        target = path
        if path.is_file():
            # rosbags chooses the format from the suffix; give it the one the content says.
            magic = _magic(path)
            suffix = next((s for m, s in _MAGIC.items() if magic.startswith(m)), path.suffix)
            if suffix != path.suffix:
                tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
                target = tmp / f"bag{suffix}"
                target.symlink_to(path.resolve())
        try:
            store = typesys.get_typestore(typesys.Stores.ROS2_HUMBLE)
            reader = highlevel.AnyReader([target], default_typestore=store)
            stack.enter_context(reader)
        except Exception as err:  # rosbags raises many types on damaged input
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise LogFormatError(
                f"{source}: not a readable ROS bag ({first})", file=source
            ) from err
        yield reader


def _label(k: int, bag_ns: Sequence[int]) -> str:
    return f"message {k} (bag time {(bag_ns[k] - bag_ns[0]) * 1e-9:.6f} s)"


def read_rosbag(path: str | os.PathLike[str], options: ReaderOptions | None = None) -> Log:
    """Read the ``sensor_msgs/JointState`` messages of one topic into a :class:`Log`.

    Args:
        path: a ROS 2 bag directory, a ``.db3`` or ``.mcap`` file, or a ROS 1 ``.bag`` file.
        options: the reader options of bags (:class:`~dynid.logs.ReaderOptions`): ``topic``
            (``None``: the bag's only JointState topic), ``joints`` (every kept message must
            name them all; default: the topic's most frequent name set), ``stamps`` and
            ``effort`` (``"torque"`` [N·m], the default, or ``"current"`` [A]).

    Returns:
        The log: ``q`` [rad] from ``position``, ``tau`` [N·m] (or ``current`` [A]) from
        ``effort``, ``dq`` [rad/s] from ``velocity`` when every kept message has it; ``meta``
        holds ``format``, ``topic``, ``stamps``, ``t0_ns``, ``skipped`` (message counts by
        reason) and ``notes``.

    Raises:
        LogFormatError: unreadable bag, a directory without ``metadata.yaml``, topic missing or
            not JointState, no usable message, arrays whose length differs from the names,
            NaN/Inf, stamps that repeat or go back.
        JointMismatchError: a message that names a joint twice.
        MissingDependencyError: rosbags is not installed.
    """
    path = Path(path)
    source = str(path)
    options = options or ReaderOptions()
    if not path.exists():
        raise LogFormatError(f"{source}: no such file or directory", file=source)
    if path.is_dir() and not (path / "metadata.yaml").is_file():
        raise LogFormatError(
            f"{source}: a directory without metadata.yaml, so not a ROS 2 bag", file=source
        )
    try:
        with _open(path, source) as reader:
            kind = "rosbag2" if reader.is2 else "rosbag1"
            conns = _connections(reader, options.topic, source)
            topic = conns[0].topic
            rows = _rows(reader, conns, source)
    except DynidError:
        raise
    except Exception as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise LogFormatError(f"{source}: damaged ROS bag ({first})", file=source) from err
    if not rows:
        raise LogFormatError(f"{source}: topic {topic} has no messages", file=source)
    return _assemble(rows, _Topic(source, kind, topic), options)


def _rows(reader: AnyReader, conns: list[Connection], source: str) -> list[Row]:
    """Every message of ``conns`` as a :data:`Row`, decoded fast where that is safe."""
    fast = _fast_decoder(reader, source)
    names_cache: dict[tuple[str, ...], tuple[str, ...]] = {}

    def slow(raw: bytes, bag_ns: int) -> Row:
        # deserialize is typed to return object; a JOINT_STATE connection yields a JointState.
        msg = cast("JointState", reader.deserialize(raw, JOINT_STATE))
        stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
        key = tuple(msg.name)
        names = names_cache.setdefault(key, key)
        return (stamp, int(bag_ns), names, msg.position, msg.velocity, msg.effort)

    rows: list[Row] = []
    for _, bag_ns, raw in reader.messages(connections=conns):
        row = None
        if fast is not None:
            try:
                row = fast(raw, bag_ns, names_cache)
            except (struct.error, ValueError, IndexError, UnicodeDecodeError):
                row = None
            if not rows and row is not None and not _same(row, slow(raw, bag_ns)):
                fast, row = None, None  # never trust the fast path on a mismatch
        rows.append(slow(raw, bag_ns) if row is None else row)
    return rows


def _fast_decoder(reader: AnyReader, source: str = "bag") -> _Decoder | None:
    """A decoder of raw JointState messages, faster than rosbags' generic one, or None.

    Used only when the bag's JointState, Header and Time definitions are the standard ones; the
    caller also checks its result against rosbags on the first message.
    """
    typesys = _rosbags("typesys", source)
    store = typesys.get_typestore(
        typesys.Stores.ROS2_HUMBLE if reader.is2 else typesys.Stores.ROS1_NOETIC
    )
    types = (JOINT_STATE, "std_msgs/msg/Header", "builtin_interfaces/msg/Time")
    try:
        if any(reader.typestore.fielddefs[t] != store.fielddefs[t] for t in types):
            return None
    except KeyError:
        return None
    return _Decoder(bool(reader.is2))


class _Decoder:
    """Decoder of raw JointState messages (little-endian CDR for ROS 2, or ROS 1).

    Consecutive messages usually name the same joints: when the bytes of the names section equal
    the previous message's at the same offset, its decoded names are reused (one comparison
    instead of a parse per name).
    """

    def __init__(self, ros2: bool) -> None:
        self.ros2 = ros2
        self.names: dict[tuple[str, ...], tuple[str, ...]] = {}
        self.last: tuple[int, bytes, int, tuple[str, ...]] = (-1, b"", -1, ())
        self.doubles: dict[int, struct.Struct] = {}

    def _floats(self, buf: memoryview, off: int) -> tuple[tuple[float, ...], int]:
        if self.ros2:
            off = (off + 3) & ~3
        count = _U32.unpack_from(buf, off)[0]
        off += 4
        if not count:
            return (), off
        if self.ros2:
            off = (off + 7) & ~7
        fmt = self.doubles.get(count)
        if fmt is None:
            fmt = self.doubles.setdefault(count, struct.Struct(f"<{count}d"))
        return fmt.unpack_from(buf, off), off + 8 * count

    def __call__(
        self, raw: bytes, bag_ns: int, names_cache: dict[tuple[str, ...], tuple[str, ...]]
    ) -> Row:
        if self.ros2:
            if raw[:2] != b"\x00\x01":
                raise ValueError("not little-endian CDR")
            buf = memoryview(raw)[4:]  # CDR alignment counts from after the 4-byte header
            sec, nsec = _STAMP2.unpack_from(buf, 0)
            off = 12 + _U32.unpack_from(buf, 8)[0]
            off = (off + 3) & ~3
        else:
            buf = memoryview(raw)
            _, sec, nsec = _STAMP1.unpack_from(buf, 0)
            off = 16 + _U32.unpack_from(buf, 12)[0]
        start, region, end, names = self.last
        if off == start and buf[off:end] == region:
            off = end
        else:
            start = off
            count = _U32.unpack_from(buf, off)[0]
            off += 4
            decoded = []
            for _ in range(count):
                if self.ros2:
                    off = (off + 3) & ~3
                n = _U32.unpack_from(buf, off)[0]
                stop = off + 3 + n if self.ros2 else off + 4 + n  # CDR strings end with NUL
                decoded.append(str(buf[off + 4 : stop], "utf-8"))
                off += 4 + n
            key = tuple(decoded)
            names = names_cache.setdefault(key, key)
            self.last = (start, bytes(buf[start:off]), off, names)
        pos, off = self._floats(buf, off)
        vel, off = self._floats(buf, off)
        eff, off = self._floats(buf, off)
        if off > len(buf) or (not self.ros2 and off != len(buf)):
            raise ValueError("message size does not match its content")
        return (sec * 1_000_000_000 + nsec, int(bag_ns), names, pos, vel, eff)


def _same(a: Row, b: Row) -> bool:
    return a[:3] == b[:3] and all(
        np.array_equal(np.asarray(x, float), np.asarray(y, float))
        for x, y in zip(a[3:], b[3:], strict=True)
    )


def _connections(reader: AnyReader, topic: str | None, source: str) -> list[Connection]:
    states = sorted({c.topic for c in reader.connections if c.msgtype == JOINT_STATE})
    if topic is None:
        if len(states) != 1:
            found = ", ".join(states) if states else "none"
            raise LogFormatError(
                f"{source}: choose the JointState topic (JointState topics: {found})", file=source
            )
        topic = states[0]
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        found = ", ".join(states) if states else "none"
        raise LogFormatError(
            f"{source}: no topic {topic} (JointState topics in the bag: {found})", file=source
        )
    types = sorted({c.msgtype for c in conns})
    if types != [JOINT_STATE]:
        raise LogFormatError(
            f"{source}: topic {topic} carries {', '.join(types)}, not {JOINT_STATE}", file=source
        )
    return conns


@dataclass(frozen=True)
class _Topic:
    """Where the messages came from, for the log's meta and messages."""

    source: str
    kind: str
    topic: str


@dataclass
class _Part:
    """The kept messages of one name layout: message indices and their (rows, joints) values."""

    messages: list[int]
    q: np.ndarray
    effort: np.ndarray
    dq: np.ndarray | None
    some_velocity: bool


def _layouts(rows: list[Row]) -> dict[tuple[str, ...], list[int]]:
    """Name layout (the names tuple of a message) → its message indices, in message order."""
    # Readers intern the names tuples, so identical layouts share one object: group by id.
    by_id: dict[int, list[int]] = {}
    for k, row in enumerate(rows):
        by_id.setdefault(id(row[2]), []).append(k)
    groups: dict[tuple[str, ...], list[int]] = {}
    for ks in by_id.values():
        group = groups.setdefault(rows[ks[0]][2], [])
        if group:  # equal names in distinct objects (not interned): keep message order
            ks = sorted(group + ks)
            group.clear()
        group.extend(ks)
    return groups


def _joint_set(
    groups: dict[tuple[str, ...], list[int]], joints: Sequence[str] | None, where: _Topic
) -> tuple[tuple[str, ...], list[str]]:
    """The joints to extract (given, or the most frequent name set) and a note on the others."""
    if joints is not None:
        return tuple(joints), []
    sets: Counter[frozenset[str]] = Counter()
    for key, ks in groups.items():
        sets[frozenset(key)] += len(ks)
    chosen = max(sets, key=sets.__getitem__)
    first = min((ks[0], key) for key, ks in groups.items() if frozenset(key) == chosen)[1]
    others = sorted(set().union(*sets) - chosen)
    if not others:
        return tuple(first), []
    n_other = sum(sets.values()) - sets[chosen]
    return tuple(first), [
        f"{where.source}: joints {', '.join(others)} are published in {n_other} other messages "
        f"on {where.topic} (another publisher?): ignored"
    ]


def _part(
    rows: list[Row],
    key: tuple[str, ...],
    ks: list[int],
    names: tuple[str, ...],
    skipped: Counter[str],
    errors: list[tuple[int, InputError]],
    where: _Topic,
) -> _Part | None:
    """The samples of the messages ``ks`` of name layout ``key``; None if none is kept.

    Messages without positions or efforts are counted in ``skipped``; malformed ones are
    appended to ``errors`` (the first in message order is raised).
    """
    source, bag_all = where.source, [r[1] for r in rows]
    if len(set(key)) != len(key):
        dup = sorted({n for n in key if key.count(n) > 1})
        message = f"{source}: {_label(ks[0], bag_all)} names joint {', '.join(dup)} twice"
        errors.append((ks[0], JointMismatchError(message, file=source, joint=dup[0], row=ks[0])))
        return None
    if not set(names) <= set(key):
        skipped["without all joints"] += len(ks)
        return None
    columns: tuple[tuple[str, Literal[3, 4, 5]], ...] = (
        ("position", 3),
        ("velocity", 4),
        ("effort", 5),
    )
    lengths = {
        label: np.fromiter((len(rows[k][col]) for k in ks), dtype=np.int64, count=len(ks))
        for label, col in columns
    }
    malformed = False
    for label, n in lengths.items():
        bad = (n != 0) & (n != len(key))
        if bad.any():
            malformed = True
            i = int(np.argmax(bad))
            message = (
                f"{source}: {_label(ks[i], bag_all)} has {len(key)} names but {n[i]} {label} values"
            )
            errors.append((ks[i], LogFormatError(message, file=source, column=label, row=ks[i])))
    if malformed:
        return None
    no_pos = lengths["position"] == 0
    no_eff = ~no_pos & (lengths["effort"] == 0)
    skipped["without positions"] += int(no_pos.sum())
    skipped["without efforts"] += int(no_eff.sum())
    ok = ~no_pos & ~no_eff
    sel = np.asarray(ks)[ok].tolist()
    if not sel:
        return None
    idx = [key.index(n) for n in names]

    def block(col: int) -> np.ndarray:
        data = np.array([rows[k][col] for k in sel], dtype=float).reshape(len(sel), len(key))
        return data[:, idx]

    has_vel = lengths["velocity"][ok] > 0
    dq = block(4) if has_vel.all() else None
    return _Part(sel, block(3), block(5), dq, bool(has_vel.any()))


def _time(
    rows: list[Row], keep: list[int], stamps: Stamps, notes: list[str], where: _Topic
) -> tuple[np.ndarray, str, int]:
    """``t`` [s] from 0 at the kept messages, the stamps used, and the first stamp [ns]."""
    bag_all = [r[1] for r in rows]
    header = np.array([rows[k][0] for k in keep], dtype=np.int64)
    bag = np.array([rows[k][1] for k in keep], dtype=np.int64)
    used = stamps
    if stamps == "auto":
        used = "header" if np.all(header > 0) else "bag"
        if used == "bag":
            notes.append(
                f"{where.source}: {int(np.sum(header <= 0))} messages have no header stamp: used "
                "the bag's receive time for all messages"
            )
    elif stamps == "header" and np.any(header <= 0):
        k = keep[int(np.argmax(header <= 0))]
        raise LogFormatError(
            f"{where.source}: {_label(k, bag_all)} has a zero header stamp; use stamps='bag'",
            file=where.source,
            row=k,
        )
    ns = header if used == "header" else bag
    return (ns - ns[0]).astype(float) * 1e-9, used, int(ns[0])


def _assemble(rows: list[Row], where: _Topic, options: ReaderOptions) -> Log:
    """The log of the decoded messages ``rows`` of one topic (module docstring's rules)."""
    source, bag_all = where.source, [r[1] for r in rows]
    groups = _layouts(rows)
    names, notes = _joint_set(groups, options.joints, where)
    skipped: Counter[str] = Counter()
    errors: list[tuple[int, InputError]] = []
    parts = [_part(rows, key, ks, names, skipped, errors, where) for key, ks in groups.items()]
    if errors:
        raise min(errors, key=lambda e: e[0])[1]
    kept = [p for p in parts if p is not None]
    skipped = Counter({why: n for why, n in skipped.items() if n})
    if not kept:
        reasons = ", ".join(f"{n} {why}" for why, n in skipped.items())
        raise LogFormatError(
            f"{source}: no message on {where.topic} has positions and efforts of joints "
            f"{', '.join(names)} ({reasons})",
            file=source,
        )
    if skipped:
        notes.append(
            f"{source}: skipped "
            + ", ".join(f"{n} messages {why}" for why, n in skipped.items())
            + f" of {len(rows)}"
        )
    unsorted = np.concatenate([np.asarray(p.messages) for p in kept])
    order = np.argsort(unsorted, kind="stable")
    keep = unsorted[order].tolist()
    q = np.vstack([p.q for p in kept])[order]
    effort = np.vstack([p.effort for p in kept])[order]
    dq = None
    if all(p.dq is not None for p in kept):
        dq = np.vstack([p.dq for p in kept])[order]  # type: ignore[misc]
    elif any(p.some_velocity for p in kept):
        notes.append(f"{source}: some messages have no velocities: velocities dropped")
    t, used, t0_ns = _time(rows, keep, options.stamps, notes, where)

    def label(i: int) -> str:
        return _label(keep[i], bag_all)

    check_finite(q, [f"position[{j}]" for j in names], source, label)
    check_finite(effort, [f"effort[{j}]" for j in names], source, label)
    check_increasing(t, source, label, column=f"{used} stamp")
    if dq is not None:
        check_finite(dq, [f"velocity[{j}]" for j in names], source, label)
    meta = {
        "format": where.kind,
        "topic": where.topic,
        "stamps": used,
        "t0_ns": t0_ns,
        "skipped": dict(skipped),
        "notes": notes,
    }
    if options.effort == "current":
        notes.append(f"{source}: JointState.effort read as motor currents [A]")
        return Log(t=t, joint_names=names, q=q, current=effort, dq=dq, source=source, meta=meta)
    return Log(t=t, joint_names=names, q=q, tau=effort, dq=dq, source=source, meta=meta)


def write_rosbag(
    log: Log,
    path: str | os.PathLike[str],
    *,
    storage: Literal["mcap", "sqlite3", "ros1"] = "mcap",
    topic: str = "/joint_states",
    start_ns: int | None = None,
    effort: Effort | None = None,
) -> Path:
    """Write ``log`` as ``sensor_msgs/JointState`` messages, one per sample (for tests, examples).

    Header stamps and bag times are ``start_ns + round(t·1e9)``; ``start_ns`` defaults to
    ``log.meta["t0_ns"]`` or 1 s. Velocities are written when ``log.dq`` exists (else empty).
    ``effort`` carries the torques, or the motor currents with ``effort="current"`` (default: the
    torques if the log has them, else its currents).

    Args:
        log: the log.
        path: a new ROS 2 bag directory (``storage="mcap"`` or ``"sqlite3"``) or a new ROS 1
            ``.bag`` file (``"ros1"``). The bag appears only when complete.
        storage: the bag format.
        topic: the topic name.
        start_ns: time of the first sample [ns].
        effort: what to write as ``effort``: ``"torque"`` (``log.tau``) or ``"current"``
            (``log.current``).

    Raises:
        LogFormatError: ``path`` exists already, or unknown storage.
        MissingDependencyError: rosbags is not installed.
    """
    path = Path(path)
    rosbag1 = _rosbags("rosbag1", str(path))
    rosbag2 = _rosbags("rosbag2", str(path))
    typesys = _rosbags("typesys", str(path))
    if storage not in ("mcap", "sqlite3", "ros1"):
        raise LogFormatError(f"unknown bag storage {storage!r}; use mcap, sqlite3 or ros1")
    if effort is None:
        effort = "torque" if log.tau is not None else "current"
    efforts = log.tau if effort == "torque" else log.current
    if effort not in EFFORTS or efforts is None:
        field = "tau" if effort == "torque" else "current"
        raise LogFormatError(f"cannot write effort={effort!r}: the log has no {field}")
    if path.exists():
        raise LogFormatError(f"{path}: exists already; bags are never overwritten", file=str(path))
    if not path.parent.is_dir():
        raise LogFormatError(f"{path}: directory {path.parent} does not exist", file=str(path))
    start = int(log.meta.get("t0_ns", 1_000_000_000) if start_ns is None else start_ns)
    ns = start + np.round(log.t * 1e9).astype(np.int64) - round(log.t[0] * 1e9)
    stores = typesys.Stores
    store = typesys.get_typestore(stores.ROS1_NOETIC if storage == "ros1" else stores.ROS2_HUMBLE)
    types = store.types
    js, header_t, time_t = (
        types[JOINT_STATE],
        types["std_msgs/msg/Header"],
        types["builtin_interfaces/msg/Time"],
    )
    serialize = store.serialize_ros1 if storage == "ros1" else store.serialize_cdr
    names = list(log.joint_names)
    empty = np.zeros(0)
    tmpdir = Path(tempfile.mkdtemp(prefix=f".{path.name}.", dir=path.parent))
    try:
        target = tmpdir / path.name
        if storage == "ros1":
            writer = rosbag1.Writer(target)
        else:
            plugins = rosbag2.StoragePlugin
            plugin = plugins.MCAP if storage == "mcap" else plugins.SQLITE3
            writer = rosbag2.Writer(target, version=9, storage_plugin=plugin)
        with writer:
            conn = writer.add_connection(topic, JOINT_STATE, typestore=store)
            for k in range(log.n_samples):
                stamp = time_t(sec=int(ns[k] // 1_000_000_000), nanosec=int(ns[k] % 1_000_000_000))
                hdr = (
                    header_t(seq=k, stamp=stamp, frame_id="")
                    if storage == "ros1"
                    else header_t(stamp=stamp, frame_id="")
                )
                msg = js(
                    header=hdr,
                    name=names,
                    position=log.q[k],
                    velocity=empty if log.dq is None else log.dq[k],
                    effort=efforts[k],
                )
                writer.write(conn, int(ns[k]), serialize(msg, JOINT_STATE))
        os.replace(target, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path


def _write_ros1(log: Log, path: Path) -> Path:
    return write_rosbag(log, path, storage="ros1")


def _write_mcap(log: Log, path: Path) -> Path:
    return write_rosbag(log, path, storage="mcap")


def _is_directory(path: Path, head: bytes) -> bool:
    # The only format stored as a directory: the reader refuses one without metadata.yaml.
    return path.is_dir()


_OPTIONS = ("topic", "joints", "stamps", "effort")
ROS1 = LogFormat(
    name="rosbag1",
    description="ROS 1 bag",
    read=read_rosbag,
    write=_write_ros1,
    suffixes=(".bag",),
    magic=(b"#ROSBAG",),
    options=_OPTIONS,
    extra="ros",
)
ROS2 = LogFormat(
    name="rosbag2",
    description="ROS 2 bag (MCAP or sqlite3; .mcap writes an MCAP bag directory)",
    read=read_rosbag,
    write=_write_mcap,
    suffixes=(".mcap",),
    magic=(b"\x89MCAP", b"SQLite format 3\x00"),
    sniff=_is_directory,
    options=_OPTIONS,
    extra="ros",
)
