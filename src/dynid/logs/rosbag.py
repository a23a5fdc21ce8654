"""ROS bags: ``sensor_msgs/JointState`` messages read with the pure-Python ``rosbags`` package.

Reads ROS 2 bags (a directory with ``metadata.yaml``, or a bare ``.db3`` / ``.mcap`` file; sqlite3
and MCAP storage) and ROS 1 ``.bag`` files through :class:`rosbags.highlevel.AnyReader`.

What the reader does with each message (every choice is recorded in ``Log.meta["notes"]``):

* Joints are matched **by name in every message**, so the order may change between messages.
  Without ``joints=``, the joints are those of the most frequent name set on the topic (a second
  publisher on the same topic, e.g. a gripper, is then ignored and reported).
* A message without positions or without efforts (empty arrays, which JointState allows) carries no
  sample: it is **skipped** and counted; the timing step then sees a longer step there (a gap if it
  exceeds ``max_gap``). Arrays whose length differs from the names are an error.
* Velocities are kept (``Log.dq``) only if every kept message has them; otherwise dropped.
* Time: ``header.stamp`` of each message; if any stamp is zero (publishers that do not stamp), the
  bag's receive time is used for all messages. ``t`` starts at 0 s; the absolute start is
  ``meta["t0_ns"]`` [ns] (float seconds since 1970 could not hold nanoseconds).
"""

from __future__ import annotations

import contextlib
import os
import shutil
import tempfile
from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dynid.exceptions import DynidError, JointMismatchError, LogFormatError
from dynid.logs._checks import check_finite, check_increasing
from dynid.logs.base import Log

__all__ = ["JOINT_STATE", "read_rosbag", "write_rosbag"]

JOINT_STATE = "sensor_msgs/msg/JointState"
Stamps = Literal["auto", "header", "bag"]


def _magic(path: Path) -> bytes:
    with open(path, "rb") as fh:
        return fh.read(16)


@contextlib.contextmanager
def _open(path: Path, source: str) -> Iterator[Any]:
    """Open ``path`` with AnyReader, turning any failure into a one-line LogFormatError."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    with contextlib.ExitStack() as stack:
        target = path
        if path.is_file():
            # rosbags chooses the format from the suffix; give it the one the content says.
            magic = _magic(path)
            want = {b"#ROSBAG": ".bag", b"\x89MCAP": ".mcap", b"SQLite format 3": ".db3"}
            suffix = next((s for m, s in want.items() if magic.startswith(m)), path.suffix)
            if suffix != path.suffix:
                tmp = Path(stack.enter_context(tempfile.TemporaryDirectory()))
                target = tmp / f"bag{suffix}"
                target.symlink_to(path.resolve())
        try:
            reader = AnyReader([target], default_typestore=get_typestore(Stores.ROS2_HUMBLE))
            stack.enter_context(reader)
        except Exception as err:  # rosbags raises many types on damaged input
            first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
            raise LogFormatError(
                f"{source}: not a readable ROS bag ({first})", file=source
            ) from err
        yield reader


def _label(k: int, bag_ns: Sequence[int]) -> str:
    return f"message {k} (bag time {(bag_ns[k] - bag_ns[0]) * 1e-9:.6f} s)"


def read_rosbag(
    path: str | os.PathLike[str],
    *,
    topic: str | None = "/joint_states",
    joints: Sequence[str] | None = None,
    stamps: Stamps = "auto",
) -> Log:
    """Read the ``sensor_msgs/JointState`` messages of one topic into a :class:`Log`.

    Args:
        path: a ROS 2 bag directory, a ``.db3`` or ``.mcap`` file, or a ROS 1 ``.bag`` file.
        topic: the JointState topic; ``None`` takes the bag's only JointState topic.
        joints: joints to extract (every kept message must name them all); default: the most
            frequent name set of the topic.
        stamps: ``"header"`` (``header.stamp``), ``"bag"`` (receive time) or ``"auto"`` (header
            stamps unless some are zero).

    Returns:
        The log: ``q`` [rad] from ``position``, ``tau`` [N·m] from ``effort``, ``dq`` [rad/s]
        from ``velocity`` when every kept message has it; ``meta`` holds ``format``, ``topic``,
        ``stamps``, ``t0_ns``, ``skipped`` (message counts by reason) and ``notes``.

    Raises:
        LogFormatError: unreadable bag, topic missing or not JointState, no usable message,
            arrays whose length differs from the names, NaN/Inf, stamps that repeat or go back.
        JointMismatchError: a message that names a joint twice.
    """
    path = Path(path)
    source = str(path)
    if not path.exists():
        raise LogFormatError(f"{source}: no such file or directory", file=source)
    if stamps not in ("auto", "header", "bag"):
        raise LogFormatError(f"stamps must be 'auto', 'header' or 'bag', not {stamps!r}")
    try:
        with _open(path, source) as reader:
            kind = "rosbag2" if reader.is2 else "rosbag1"
            conns = _connections(reader, topic, source)
            topic = conns[0].topic
            rows = []
            for conn, bag_ns, raw in reader.messages(connections=conns):
                msg = reader.deserialize(raw, conn.msgtype)
                stamp = int(msg.header.stamp.sec) * 1_000_000_000 + int(msg.header.stamp.nanosec)
                rows.append((stamp, int(bag_ns), msg.name, msg.position, msg.velocity, msg.effort))
    except DynidError:
        raise
    except Exception as err:
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise LogFormatError(f"{source}: damaged ROS bag ({first})", file=source) from err
    if not rows:
        raise LogFormatError(f"{source}: topic {topic} has no messages", file=source)
    return _assemble(rows, source, kind, topic, joints, stamps)


def _connections(reader: Any, topic: str | None, source: str) -> list[Any]:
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


def _assemble(
    rows: list[tuple[int, int, Any, Any, Any, Any]],
    source: str,
    kind: str,
    topic: str,
    joints: Sequence[str] | None,
    stamps: Stamps,
) -> Log:
    bag_all = [r[1] for r in rows]
    notes: list[str] = []
    sets = Counter(frozenset(r[2]) for r in rows)
    if joints is None:
        chosen = max(sets, key=sets.__getitem__)
        first = next(r[2] for r in rows if frozenset(r[2]) == chosen)
        names = tuple(first)
        others = sorted(set().union(*sets) - chosen)
        if others:
            n_other = sum(sets.values()) - sets[chosen]
            notes.append(
                f"{source}: joints {', '.join(others)} are published in {n_other} other messages "
                f"on {topic} (another publisher?): ignored"
            )
    else:
        names = tuple(joints)
    skipped = Counter()
    keep: list[int] = []
    q_rows, tau_rows, dq_rows = [], [], []
    index_cache: dict[tuple[str, ...], list[int] | None] = {}
    for k, (_, _, msg_names, pos, vel, eff) in enumerate(rows):
        key = tuple(msg_names)
        if key not in index_cache:
            if len(set(key)) != len(key):
                dup = sorted({n for n in key if key.count(n) > 1})
                raise JointMismatchError(
                    f"{source}: {_label(k, bag_all)} names joint {', '.join(dup)} twice",
                    file=source,
                    joint=dup[0],
                    row=k,
                )
            index_cache[key] = [key.index(n) for n in names] if set(names) <= set(key) else None
        idx = index_cache[key]
        if idx is None:
            skipped["without all joints"] += 1
            continue
        for label, arr in (("position", pos), ("velocity", vel), ("effort", eff)):
            if len(arr) not in (0, len(key)):
                raise LogFormatError(
                    f"{source}: {_label(k, bag_all)} has {len(key)} names but {len(arr)} {label} "
                    "values",
                    file=source,
                    column=label,
                    row=k,
                )
        if len(pos) == 0:
            skipped["without positions"] += 1
            continue
        if len(eff) == 0:
            skipped["without efforts"] += 1
            continue
        keep.append(k)
        q_rows.append(np.asarray(pos, dtype=float)[idx])
        tau_rows.append(np.asarray(eff, dtype=float)[idx])
        dq_rows.append(np.asarray(vel, dtype=float)[idx] if len(vel) else None)
    if not keep:
        reasons = ", ".join(f"{n} {why}" for why, n in skipped.items())
        raise LogFormatError(
            f"{source}: no message on {topic} has positions and efforts of joints "
            f"{', '.join(names)} ({reasons})",
            file=source,
        )
    if skipped:
        notes.append(
            f"{source}: skipped "
            + ", ".join(f"{n} messages {why}" for why, n in skipped.items())
            + f" of {len(rows)}"
        )
    header = np.array([rows[k][0] for k in keep], dtype=np.int64)
    bag = np.array([rows[k][1] for k in keep], dtype=np.int64)
    used = stamps
    if stamps == "auto":
        used = "header" if np.all(header > 0) else "bag"
        if used == "bag":
            notes.append(
                f"{source}: {int(np.sum(header <= 0))} messages have no header stamp: used the "
                "bag's receive time for all messages"
            )
    elif stamps == "header" and np.any(header <= 0):
        k = keep[int(np.argmax(header <= 0))]
        raise LogFormatError(
            f"{source}: {_label(k, bag_all)} has a zero header stamp; use stamps='bag'",
            file=source,
            row=k,
        )
    ns = header if used == "header" else bag
    t = (ns - ns[0]).astype(float) * 1e-9

    def where(i: int) -> str:
        return _label(keep[i], bag_all)

    q = np.vstack(q_rows)
    tau = np.vstack(tau_rows)
    check_finite(q, [f"position[{j}]" for j in names], source, where)
    check_finite(tau, [f"effort[{j}]" for j in names], source, where)
    check_increasing(t, source, where, column=f"{used} stamp")
    dq = None
    if all(v is not None for v in dq_rows):
        dq = np.vstack(dq_rows)
        check_finite(dq, [f"velocity[{j}]" for j in names], source, where)
    elif any(v is not None for v in dq_rows):
        notes.append(f"{source}: some messages have no velocities: velocities dropped")
    meta = {
        "format": kind,
        "topic": topic,
        "stamps": used,
        "t0_ns": int(ns[0]),
        "skipped": dict(skipped),
        "notes": notes,
    }
    return Log(t=t, joint_names=names, q=q, tau=tau, dq=dq, source=source, meta=meta)


def write_rosbag(
    log: Log,
    path: str | os.PathLike[str],
    *,
    storage: Literal["mcap", "sqlite3", "ros1"] = "mcap",
    topic: str = "/joint_states",
    start_ns: int | None = None,
) -> Path:
    """Write ``log`` as ``sensor_msgs/JointState`` messages, one per sample (for tests, examples).

    Header stamps and bag times are ``start_ns + round(t·1e9)``; ``start_ns`` defaults to
    ``log.meta["t0_ns"]`` or 1 s. Velocities are written when ``log.dq`` exists (else empty).

    Args:
        log: the log.
        path: a new ROS 2 bag directory (``storage="mcap"`` or ``"sqlite3"``) or a new ROS 1
            ``.bag`` file (``"ros1"``). The bag appears only when complete.
        storage: the bag format.
        topic: the topic name.
        start_ns: time of the first sample [ns].

    Raises:
        LogFormatError: ``path`` exists already, or unknown storage.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    if storage not in ("mcap", "sqlite3", "ros1"):
        raise LogFormatError(f"unknown bag storage {storage!r}; use mcap, sqlite3 or ros1")
    if path.exists():
        raise LogFormatError(f"{path}: exists already; bags are never overwritten", file=str(path))
    if not path.parent.is_dir():
        raise LogFormatError(f"{path}: directory {path.parent} does not exist", file=str(path))
    start = int(log.meta.get("t0_ns", 1_000_000_000) if start_ns is None else start_ns)
    ns = start + np.round(log.t * 1e9).astype(np.int64) - round(log.t[0] * 1e9)
    store = get_typestore(Stores.ROS1_NOETIC if storage == "ros1" else Stores.ROS2_HUMBLE)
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
            writer: Any = Writer1(target)
        else:
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            writer = Writer(target, version=9, storage_plugin=plugin)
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
                    effort=log.tau[k],
                )
                writer.write(conn, int(ns[k]), serialize(msg, JOINT_STATE))
        os.replace(target, path)
    finally:
        shutil.rmtree(tmpdir, ignore_errors=True)
    return path
