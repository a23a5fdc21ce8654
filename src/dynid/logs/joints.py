"""Joint names of a log mapped onto the URDF's: renaming, locked and ignored joints, clear errors.

A log joint either maps onto a robot joint (same name, or renamed with ``joint_map``), or is
locked (the robot was loaded with ``load_robot(..., lock={...})``; its logged column is then
dropped), or is explicitly ignored. Anything else — a robot joint missing from the log, a log joint
the URDF does not have, two log joints mapped onto one — is a
:class:`~dynid.exceptions.JointMismatchError` that lists every offending name at once and suggests
a mapping where one is obvious.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import replace

import numpy as np

from dynid.exceptions import InputError, JointMismatchError
from dynid.logs.base import Log, map_signals

__all__ = ["match_joints", "name_by_position", "name_value_pairs", "parse_joint_map", "parse_lock"]


def _suggest(missing: Sequence[str], extra: Sequence[str]) -> list[str]:
    """Obvious renamings ``log=urdf``: an extra log joint that starts or ends with a missing name.

    Covers prefixes such as ``ur5_`` or ``arm/`` and names that differ only in case.
    """
    pairs = []
    for m in missing:
        hits = [e for e in extra if e.lower() == m.lower() or e.endswith(m) or e.startswith(m)]
        if len(hits) == 1:
            pairs.append(f"{hits[0]}={m}")
    return pairs


def match_joints(
    log: Log,
    robot_joint_names: Sequence[str],
    *,
    joint_map: Mapping[str, str] | None = None,
    lock: Mapping[str, float] | Iterable[str] | None = None,
    ignore: Iterable[str] = (),
) -> Log:
    """Return ``log`` with the robot's joints only, named and ordered as ``robot_joint_names``.

    Joints numbered rather than named (``0`` … ``n-1``, :func:`name_by_position`) are the robot's
    in model order, unless ``joint_map`` names them.

    Args:
        log: a log as read from its file.
        robot_joint_names: the joints of the (reduced) robot model, in model order.
        joint_map: log joint name → URDF joint name, for logs that name joints differently.
        lock: joints locked in the robot model (names, or the ``{name: value}`` given to
            ``load_robot``); if the log has them, their columns are dropped (with a note when the
            logged positions stray more than 1e-3 from the lock value).
        ignore: log joints to drop although the URDF does not know them.

    Raises:
        JointMismatchError: map entries for joints the log lacks; two log joints mapped onto one
            name; robot joints missing from the log; log joints the URDF lacks.
    """
    source = log.source or "log"
    joint_map = dict(joint_map or {})
    locked = dict(lock) if isinstance(lock, Mapping) else dict.fromkeys(lock or (), None)
    if not joint_map:
        log = name_by_position(log, [j for j in robot_joint_names if j not in locked])
    ignored = set(ignore)
    unknown = [k for k in joint_map if k not in log.joint_names]
    if unknown:
        raise JointMismatchError(
            f"{source}: joint map names {', '.join(unknown)}, which the log does not have (log "
            f"joints: {', '.join(log.joint_names)})",
            file=log.source,
            joint=unknown[0],
        )
    renamed = [joint_map.get(n, n) for n in log.joint_names]
    if len(set(renamed)) != len(renamed):
        clashes = sorted({n for n in renamed if renamed.count(n) > 1})
        pairs = list(zip(log.joint_names, renamed, strict=True))
        origin = [f"{c} ← {' and '.join(o for o, r in pairs if r == c)}" for c in clashes]
        raise JointMismatchError(
            f"{source}: several log joints map onto one URDF joint: {'; '.join(origin)}",
            file=log.source,
            joint=clashes[0],
        )
    required = [j for j in robot_joint_names if j not in locked]
    missing = [j for j in required if j not in renamed]
    extra = [n for n in renamed if n not in required and n not in locked and n not in ignored]
    if missing or extra:
        parts = []
        if missing:
            parts.append(f"URDF joints missing from the log: {', '.join(missing)}")
        if extra:
            parts.append(f"log joints not in the URDF: {', '.join(extra)}")
        hint = "map log names onto URDF names, lock unlogged joints, or ignore extra log joints"
        renames = _suggest(missing, extra)
        if renames:
            hint = f"perhaps map {', '.join(renames)}; or " + hint
        raise JointMismatchError(
            f"{source}: joint names do not match the URDF; {'; '.join(parts)} ({hint})",
            file=log.source,
            joint=(missing + extra)[0],
        )
    notes = list(log.notes)
    for name, value in locked.items():
        if value is None or name not in renamed:
            continue
        q = log.q[:, renamed.index(name)]
        stray = float(np.max(np.abs(q - float(value))))
        if stray > 1e-3:
            notes.append(
                f"{source}: joint {name} is locked at {float(value):g} but the log has it between "
                f"{q.min():.4g} and {q.max():.4g}; its motion is ignored"
            )
    idx = [renamed.index(j) for j in required]
    cols = map_signals(log, lambda a: a[:, idx])
    meta = {**log.meta, "notes": notes}
    if joint_map:
        meta["joint_map"] = joint_map
    dropped = [n for n in renamed if n not in required]
    if dropped:
        meta["dropped_joints"] = dropped
    return replace(log, joint_names=tuple(required), meta=meta, **cols)


def name_by_position(log: Log, robot_joint_names: Sequence[str]) -> Log:
    """``log`` with joints numbered ``0`` … ``n-1`` renamed to the robot's n joints, in order.

    Exports that number the joints instead of naming them (UR RTDE records: ``actual_q_0`` …
    ``actual_q_5``; a CSV with ``q_0`` … ``q_5``) give joints ``"0"`` … ``"n-1"``: the i-th is
    the i-th joint of the model. A log whose joints are named, or whose count differs from the
    robot's, is returned as it is (:func:`match_joints` then names what does not match).
    """
    n = log.n_joints
    names = tuple(robot_joint_names)
    numbered = tuple(str(i) for i in range(n))
    if log.joint_names != numbered or len(names) != n or set(names) & set(numbered):
        return log
    pairs = ", ".join(f"{i}={name}" for i, name in enumerate(names))
    note = f"{log.source or 'log'}: numbered joints taken in the model's order ({pairs})"
    return replace(log, joint_names=names).with_notes(note)


def name_value_pairs(items: str | Iterable[str], what: str) -> list[tuple[str, str]]:
    """``"NAME=VALUE"`` entries (repeated, or comma-separated) as (name, value) pairs.

    Raises:
        InputError: an entry without ``=`` or with an empty side (``what`` names the option).
    """
    if isinstance(items, str):
        items = [items]
    out = []
    for item in items:
        for part in item.split(","):
            part = part.strip()
            if not part:
                continue
            key, sep, value = part.partition("=")
            if not sep or not key.strip() or not value.strip():
                raise InputError(f"{what}: {part!r} is not NAME=VALUE")
            out.append((key.strip(), value.strip()))
    return out


def parse_joint_map(items: str | Iterable[str]) -> dict[str, str]:
    """Parse ``"log_name=urdf_name"`` entries (repeated, or comma-separated) into a joint map.

    Raises:
        InputError: an entry without ``=``, or a log name given twice.
    """
    out: dict[str, str] = {}
    for key, value in name_value_pairs(items, "joint map"):
        if key in out:
            raise InputError(f"joint map: {key} is mapped twice")
        out[key] = value
    return out


def parse_lock(items: str | Iterable[str]) -> dict[str, float]:
    """Parse ``"joint=value"`` entries (value [rad] or [m]) into the ``lock`` of ``load_robot``.

    Raises:
        InputError: an entry without ``=``, a value that is not a finite number, a joint twice.
    """
    out: dict[str, float] = {}
    for key, value in name_value_pairs(items, "lock"):
        try:
            number = float(value)
        except ValueError:
            raise InputError(f"lock: {key}={value}: {value!r} is not a number") from None
        if not np.isfinite(number):
            raise InputError(f"lock: {key}={value}: the value must be finite")
        if key in out:
            raise InputError(f"lock: {key} is given twice")
        out[key] = number
    return out
