r"""Motor currents to joint torques: :math:`\tau_j = K_j\, i_j` with a drive gain per joint.

Arms without joint torque sensors (UR, most industrial arms) log the motor currents
:math:`i_j` [A]; the joint torque is the current times the drive gain :math:`K_j` [N·m/A], the
gear ratio :math:`G_j` times the motor's torque constant :math:`K_{T,j}` (:func:`motor_gains`).
Manufacturers rarely publish both, and the product the data's authors use is usually identified
with a known payload (:func:`dynid.identification.identify_drive_gains`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

import numpy as np

from dynid.exceptions import InputError, JointMismatchError, LogFormatError
from dynid.logs.base import Log

__all__ = ["DRIVE_GAIN_HINT", "apply_drive_gains", "check_gains", "motor_gains"]

#: What to pass when a log has currents but no torques (CLI and library spellings).
DRIVE_GAIN_HINT = (
    "pass drive gains: --drive-gain JOINT=K [N·m/A] (or --gear-ratio JOINT=G with "
    "--torque-constant JOINT=KT [N·m/A]), drive_gains={joint: K} in the library, or identify "
    "them with dynid gains"
)


def check_gains(gains: Mapping[str, float], what: str = "drive gain") -> dict[str, float]:
    """``gains`` as floats, each finite and positive.

    Raises:
        InputError: a gain that is not a number, not finite or not positive (naming the joint).
    """
    out: dict[str, float] = {}
    for joint, value in gains.items():
        try:
            k = float(value)
        except (TypeError, ValueError):
            raise InputError(
                f"{what} of joint {joint}: {value!r} is not a number", joint=joint
            ) from None
        if not (math.isfinite(k) and k > 0):
            raise InputError(
                f"{what} of joint {joint} is {value!r}: it must be a finite number above 0",
                joint=joint,
            )
        out[str(joint)] = k
    return out


def motor_gains(
    gear_ratio: Mapping[str, float], torque_constant: Mapping[str, float]
) -> dict[str, float]:
    """Drive gains :math:`K_j = G_j K_{T,j}` [N·m/A] from gear ratios and torque constants.

    Args:
        gear_ratio: joint → gear ratio G (motor turns per joint turn, > 0).
        torque_constant: joint → motor torque constant K_T [N·m/A] (> 0).

    Raises:
        InputError: a joint given in one mapping but not the other, a value that is not a finite
            positive number.
    """
    g = check_gains(gear_ratio, "gear ratio")
    kt = check_gains(torque_constant, "torque constant")
    only_g = [j for j in g if j not in kt]
    only_kt = [j for j in kt if j not in g]
    if only_g or only_kt:
        joint = (only_g + only_kt)[0]
        which = "a gear ratio but no torque constant" if only_g else "a torque constant but no gear"
        which += "" if only_g else " ratio"
        raise InputError(
            f"joint {joint} has {which}: give both for every joint (drive gain = gear ratio × "
            "torque constant)",
            joint=joint,
        )
    return {j: g[j] * kt[j] for j in g}


def apply_drive_gains(log: Log, gains: Mapping[str, float]) -> Log:
    r"""The log with torques :math:`\tau_j = K_j i_j` [N·m] from its motor currents [A].

    Args:
        log: a log with ``current`` (K, n) [A].
        gains: joint → drive gain K [N·m/A], for the log's joint names. A log of currents only
            needs a gain for every joint; a log that also has torques keeps the torques of the
            joints ``gains`` leaves out (the given gains override the others, with a note).

    Returns:
        A copy with ``tau`` = K ⊙ current (``current`` kept); ``meta["notes"]`` says so, and
        ``meta["drive_gains"]`` holds the gains applied.

    Raises:
        InputError: a gain that is not finite or not positive.
        JointMismatchError: a gain for a joint the log does not have.
        LogFormatError: a log without currents, or a log of currents only with joints left
            without a gain.
    """
    source = log.source or "log"
    k = check_gains(gains)
    unknown = [j for j in k if j not in log.joint_names]
    if unknown:
        raise JointMismatchError(
            f"{source}: drive gain for joint {unknown[0]}, which the log does not have (joints: "
            f"{', '.join(log.joint_names)})",
            file=log.source,
            joint=unknown[0],
        )
    if log.current is None:
        raise LogFormatError(
            f"{source}: drive gains given, but the log has no motor currents (i_<joint> columns, "
            "or effort='current' for ROS bags) to apply them to",
            file=log.source,
        )
    missing = [j for j in log.joint_names if j not in k]
    if log.tau is None and missing:
        raise LogFormatError(
            f"{source}: no drive gain for joint{'s' if len(missing) > 1 else ''} "
            f"{', '.join(missing)}; the log has motor currents only, so every joint needs one",
            file=log.source,
            joint=missing[0],
        )
    cols = [log.joint_names.index(j) for j in log.joint_names if j in k]
    tau = np.array(log.current, dtype=float) if log.tau is None else np.array(log.tau, dtype=float)
    gain = np.array([k[log.joint_names[c]] for c in cols])
    tau[:, cols] = log.current[:, cols] * gain
    shown = ", ".join(f"{log.joint_names[c]}={k[log.joint_names[c]]:.6g}" for c in cols)
    if log.tau is None:
        note = f"{source}: torques = drive gain × motor current ({shown} N·m/A)"
    else:
        note = (
            f"{source}: the log's torques of {', '.join(log.joint_names[c] for c in cols)} "
            f"replaced by drive gain × motor current ({shown} N·m/A)"
        )
    meta = {**log.meta, "drive_gains": {log.joint_names[c]: k[log.joint_names[c]] for c in cols}}
    return replace(log, tau=tau, meta=meta).with_notes(note)
