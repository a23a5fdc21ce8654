"""Options every subcommand parses the same way: per-joint values, ``--lock``, how logs are read.

One syntax for per-joint values in every command: ``--kp 50`` (every joint), ``--kp
shoulder=80`` (one joint, repeatable), both (the named joint overrides the bare value), or the
list form ``--kp 80,60,40`` (one value per joint, in the robot's joint order). Entries can be
repeated or comma-separated: ``--kp shoulder=80,elbow=60``.

No numpy here: ``dynid --help`` imports every command module.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Iterable, Sequence
from typing import TYPE_CHECKING

from dynid.exceptions import InputError, JointMismatchError
from dynid.logs.joints import parse_lock
from dynid.logs.options import ReaderOptions, parse_columns

if TYPE_CHECKING:
    from dynid.logs.options import ReaderOptions

__all__ = [
    "add_lock_option",
    "add_log_options",
    "add_per_joint_option",
    "add_reader_options",
    "joint_value",
    "lock_option",
    "per_joint",
    "per_joint_pairs",
    "reader_options",
]


def joint_value(text: str) -> list[tuple[str | None, str]]:
    """Argparse ``type`` for per-joint options: ``"[JOINT=]VALUE[,...]"`` → [(joint, value)].

    The values stay text here (converted by :func:`per_joint` with the option's name in the
    message); ``JOINT`` is ``None`` for bare values.
    """
    out: list[tuple[str | None, str]] = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        name, sep, value = part.partition("=")
        if not sep:
            out.append((None, part))
            continue
        if not name.strip() or not value.strip():
            raise argparse.ArgumentTypeError(f"{part!r} is not JOINT=VALUE or VALUE")
        out.append((name.strip(), value.strip()))
    if not out:
        raise argparse.ArgumentTypeError(f"{text!r} holds no value")
    return out


def _number(option: str, text: str, *, joint: str | None = None, allow_inf: bool = False) -> float:
    where = f"{joint}=" if joint else ""
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"--{option} {where}{text}: {text!r} is not a number") from None
    if math.isnan(value) or (math.isinf(value) and not allow_inf):
        raise InputError(f"--{option} {where}{text}: the value must be finite")
    return value


def _flatten(
    items: Iterable[Sequence[tuple[str | None, str]] | tuple[str | None, str]] | None,
) -> list[tuple[str | None, str]]:
    flat: list[tuple[str | None, str]] = []
    for item in items or []:
        if isinstance(item, tuple):
            flat.append(item)  # one (joint, value) pair
        else:
            flat.extend(item)
    return flat


def per_joint(
    option: str,
    items: Iterable[Sequence[tuple[str | None, str]] | tuple[str | None, str]] | None,
    joints: Sequence[str],
    *,
    allow_inf: bool = False,
) -> dict[str, float] | None:
    """The values of a repeated per-joint option as ``{joint: value}`` (``None`` if not given).

    Args:
        option: the option's name without dashes, for messages (``"kp"``).
        items: what argparse collected with ``type=joint_value`` (``action="append"``, or a
            single value).
        joints: the robot's joint names, in order.
        allow_inf: accept ``inf`` (for options where it means "no limit"; NaN is refused).

    Raises:
        InputError: a value that is not a finite number, an unknown joint, a joint given twice,
            or a bare list whose length is neither 1 nor the number of joints.
    """
    flat = _flatten(items)
    if not flat:
        return None
    bare = [value for joint, value in flat if joint is None]
    named = [(joint, value) for joint, value in flat if joint is not None]
    out: dict[str, float] = {}
    if len(bare) == 1:
        out = dict.fromkeys(joints, _number(option, bare[0], allow_inf=allow_inf))
    elif len(bare) == len(joints):
        out = {
            j: _number(option, v, joint=j, allow_inf=allow_inf)
            for j, v in zip(joints, bare, strict=True)
        }
    elif bare:
        raise InputError(
            f"--{option} has {len(bare)} bare values; give 1 (every joint), {len(joints)} (one "
            f"per joint, in the order {', '.join(joints)}) or JOINT=VALUE"
        )
    seen: set[str] = set()
    unknown = [joint for joint, _ in named if joint not in joints]
    if unknown:
        raise JointMismatchError(
            f"--{option}: no joint {unknown[0]!r} in the robot (joints: {', '.join(joints)})",
            joint=unknown[0],
        )
    for joint, value in named:
        if joint in seen:
            raise InputError(f"--{option}: joint {joint} is given twice")
        seen.add(joint)
        out[joint] = _number(option, value, joint=joint, allow_inf=allow_inf)
    return out


def per_joint_pairs(
    option: str,
    items: Iterable[Sequence[tuple[str | None, str]] | tuple[str | None, str]] | None,
    joints: Sequence[str],
) -> dict[str, tuple[float, float]] | None:
    """``--option JOINT=LO,HI`` (repeatable) as ``{joint: (lo, hi)}``; ``None`` if not given.

    With :func:`joint_value` as the type, ``JOINT=LO,HI`` arrives as ``[(JOINT, LO), (None,
    HI)]``: a bare value right after a named one is its upper bound.
    """
    flat = _flatten(items)
    if not flat:
        return None
    out: dict[str, tuple[float, float]] = {}
    i = 0
    while i < len(flat):
        joint, low = flat[i]
        if joint is None or i + 1 >= len(flat) or flat[i + 1][0] is not None:
            shown = f"{joint}={low}" if joint else low
            raise InputError(f"--{option} {shown}: expected JOINT=LO,HI")
        high = flat[i + 1][1]
        if joint not in joints:
            raise JointMismatchError(
                f"--{option}: no joint {joint!r} in the robot (joints: {', '.join(joints)})",
                joint=joint,
            )
        if joint in out:
            raise InputError(f"--{option}: joint {joint} is given twice")
        lo, hi = _number(option, low, joint=joint), _number(option, high, joint=joint)
        if not lo < hi:
            raise InputError(f"--{option} {joint}={low},{high}: LO must be below HI")
        out[joint] = (lo, hi)
        i += 2
    return out


def add_lock_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    what: str = "the log lacks (e.g. a gripper finger)",
) -> None:
    """The ``--lock JOINT=VALUE`` option, the same in every command.

    Args:
        parser: the (sub)command's parser or argument group.
        what: which joints one removes, for the help text.
    """
    parser.add_argument(
        "--lock",
        action="append",
        default=[],
        metavar="JOINT=VALUE",
        help=f"remove a joint {what}, locked at VALUE [rad or m] (repeatable, or comma-separated)",
    )


def add_reader_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, effort: str | None = None
) -> None:
    """How log files are read, the same in every command that reads them.

    ``--topic`` (ROS bags), ``--effort torque|current`` and ``--columns LAYOUT=FILE``: the
    fields of :class:`dynid.logs.ReaderOptions`, which :func:`reader_options` builds.

    Args:
        parser: the (sub)command's parser or argument group.
        effort: the command's default ``--effort`` (``None``: each format's own).
    """
    parser.add_argument(
        "--topic",
        default="/joint_states",
        help="ROS bags: the sensor_msgs/JointState topic (default /joint_states)",
    )
    default = effort or "torque for ROS bags, current for UR RTDE records"
    parser.add_argument(
        "--effort",
        choices=("torque", "current"),
        default=effort,
        help="the logs' effort channel: joint torques [N·m] or motor currents [A] (ROS bags: "
        "what JointState.effort holds; UR RTDE records: torque reads target_moment, current "
        f"reads actual_current; default {default})",
    )
    parser.add_argument(
        "--columns",
        action="append",
        default=[],
        metavar="LAYOUT=FILE",
        help="the file's names of the log layout's columns (CSV, NPZ): time=NAME, a prefix "
        "(q_=PREFIX, also tau_, i_, dq_, ...) or one column (q_JOINT=NAME); repeatable or "
        "comma-separated, e.g. --columns time=stamp,q_=pos_,tau_=eff_",
    )


def reader_options(args: argparse.Namespace) -> ReaderOptions:
    """The :class:`dynid.logs.ReaderOptions` of the options :func:`add_reader_options` adds.

    Raises:
        InputError: a ``--columns`` entry that is not ``LAYOUT=FILE`` or not a layout name.
    """
    columns = parse_columns(args.columns) if args.columns else {}
    return ReaderOptions(topic=args.topic, effort=args.effort, columns=columns)


def add_log_options(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup,
    what: str = "the logs lack (e.g. a gripper finger)",
    effort: str | None = None,
) -> None:
    """How logs are read onto the robot, the same in every command that reads them.

    ``--lock`` (:func:`add_lock_option`), ``--joint-map LOG_NAME=URDF_NAME``, the reader
    options (:func:`add_reader_options`: ``--topic``, ``--effort``, ``--columns``) and
    ``--max-gap PERIODS``, for :func:`dynid.logs.read_log` and :func:`dynid.logs.prepare_logs`.

    Args:
        parser: the (sub)command's parser or argument group.
        what: which joints ``--lock`` removes, for the help text.
        effort: the command's default ``--effort`` (``None``: each format's own).
    """
    add_lock_option(parser, what)
    parser.add_argument(
        "--joint-map",
        action="append",
        default=[],
        metavar="LOG_NAME=URDF_NAME",
        help="rename a log joint to the URDF's name (repeatable, or comma-separated)",
    )
    add_reader_options(parser, effort)
    parser.add_argument(
        "--max-gap",
        type=float,
        default=None,
        metavar="PERIODS",
        help="steps longer than this many sampling periods split a log (default: decided from "
        "the motion: steps it can be interpolated across are bridged, see the report's data "
        "quality)",
    )


def add_per_joint_option(
    parser: argparse.ArgumentParser | argparse._ArgumentGroup, flag: str, what: str
) -> None:
    """A per-joint option in the one syntax of every command (module docstring).

    Args:
        parser: the (sub)command's parser or argument group.
        flag: the option, e.g. ``"--kp"``.
        what: what the values are, with their unit, for the help text.
    """
    parser.add_argument(
        flag,
        type=joint_value,
        action="append",
        metavar="[JOINT=]VALUE",
        help=f"{what}: VALUE for every joint, JOINT=VALUE (repeatable), or one value per joint "
        "in the robot's order (V1,V2,...)",
    )


def lock_option(items: Sequence[str] | None) -> dict[str, float] | None:
    """The parsed ``--lock`` entries (:func:`dynid.logs.parse_lock`), ``None`` if there are none.

    Raises:
        InputError: an entry that is not ``JOINT=NUMBER``, a value that is not finite, a joint
            given twice.
    """
    if not items:
        return None

    return parse_lock(items)
