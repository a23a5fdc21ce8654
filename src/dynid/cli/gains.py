r"""``dynid gains``: identify drive gains [N·m/A] from motions with and without a known payload.

Example::

    dynid gains --urdf ur10e.urdf --unloaded run.csv --loaded run_load.csv \
        --payload-mass 2.805 --link ee_link --report gains.json

Also the drive-gain options that ``dynid identify`` shares (:func:`add_drive_gain_options`,
:func:`drive_gain_values`): ``--drive-gain JOINT=K``, or ``--gear-ratio JOINT=G`` with
``--torque-constant JOINT=KT`` (gain = G·KT), in the per-joint syntax of every command.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from dynid._util.io import atomic_path, check_not_input
from dynid.cli import COMMANDS
from dynid.cli.options import (
    add_log_options,
    add_per_joint_option,
    lock_option,
    per_joint,
    reader_options,
)
from dynid.dynamics.terms import DRIVE_GAIN_TERMS, LOAD_TERMS, TERMS
from dynid.exceptions import InputError
from dynid.identification.gains import identify_drive_gains
from dynid.logs import LogOptions, motor_gains, parse_joint_map
from dynid.logs.drive_gains import check_gains
from dynid.model.robot import load_robot

__all__ = [
    "DEFAULT_TERMS",
    "add_drive_gain_options",
    "drive_gain_values",
    "register",
    "run",
]

#: Joint terms ``--terms`` accepts (the load-dependent ones need a reference model).
_TERMS = tuple(t for t in TERMS if t not in LOAD_TERMS)
#: ``dynid.identification.gains.DEFAULT_TERMS``, from a module without numpy (``--help`` must not
#: import it).
DEFAULT_TERMS = DRIVE_GAIN_TERMS


def add_drive_gain_options(parser: argparse.ArgumentParser | argparse._ArgumentGroup) -> None:
    """``--drive-gain``, ``--gear-ratio`` and ``--torque-constant``."""
    add_per_joint_option(
        parser,
        "--drive-gain",
        "drive gain K [N·m/A]: the logs' torques are K × their motor currents (i_<joint> "
        "columns, or --effort current for ROS bags); overrides their tau_<joint> columns",
    )
    add_per_joint_option(
        parser, "--gear-ratio", "gear ratio G, with --torque-constant: drive gain K = G·KT"
    )
    add_per_joint_option(
        parser, "--torque-constant", "motor torque constant KT [N·m/A], with --gear-ratio"
    )


def drive_gain_values(
    args: argparse.Namespace, joints: Sequence[str] | None = None, *, urdf: str | None = None
) -> dict[str, float] | None:
    """The drive gains the options give, ``{joint: K}`` [N·m/A], or ``None`` if none.

    Args:
        args: parsed arguments with ``drive_gain``, ``gear_ratio``, ``torque_constant``.
        joints: the robot's joints; default: those of the robot ``urdf`` (loaded only when a
            gain option is given, with ``args.lock``).
        urdf: the robot, when ``joints`` is not given.

    Raises:
        InputError: a value that is not a positive number, a gear ratio without torque constant
            (or the reverse), a joint with both a drive gain and a gear ratio.
        JointMismatchError: an unknown joint.
    """
    given = [args.drive_gain, args.gear_ratio, args.torque_constant]
    if not any(given):
        return None

    if joints is None:
        assert urdf is not None, "drive_gain_values needs joints or urdf"
        joints = load_robot(urdf, lock=lock_option(getattr(args, "lock", None))).joint_names
    direct = per_joint("drive-gain", args.drive_gain, joints) or {}
    gear = per_joint("gear-ratio", args.gear_ratio, joints)
    kt = per_joint("torque-constant", args.torque_constant, joints)
    out = check_gains(direct)
    if gear is not None or kt is not None:
        if gear is None or kt is None:
            missing = "--gear-ratio" if gear is None else "--torque-constant"
            raise InputError(f"{missing} is missing: drive gain = gear ratio × torque constant")
        both = [j for j in motor_gains(gear, kt) if j in out]
        if both:
            raise InputError(
                f"joint {both[0]} has both --drive-gain and --gear-ratio/--torque-constant; give "
                "one of them",
                joint=both[0],
            )
        out.update(motor_gains(gear, kt))
    return out


def _com(text: str) -> list[float]:
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z [m]") from None
    if len(values) != 3:
        raise argparse.ArgumentTypeError(f"{text!r} is not X,Y,Z [m] (3 numbers)")
    return values


def _terms(text: str) -> tuple[str, ...]:
    items = tuple(t.strip() for t in text.split(",") if t.strip())
    unknown = [t for t in items if t not in _TERMS]
    if unknown or not items:
        raise argparse.ArgumentTypeError(
            f"{text!r}: joint terms are a comma-separated list of {', '.join(_TERMS)}"
        )
    return items


def register(subparsers: Any) -> None:
    """Add the ``gains`` subcommand."""
    p = subparsers.add_parser(
        "gains",
        help=COMMANDS["gains"],
        description="Identify each joint's drive gain K (joint torque = K × motor current) from "
        "logs of the same robot without and with a payload of known mass fixed to a link: the "
        "robot's own parameters, its joint friction and the payload's centre of mass and "
        "inertia are estimated with the gains, and the payload's mass fixes their scale. "
        "Prints the gains with their standard deviations and says which ones the data do not "
        "determine (a wrist whose torque the payload barely changes).",
    )
    p.add_argument(
        "--urdf",
        "--model",
        dest="urdf",
        required=True,
        help="robot: a URDF or MJCF file, 'arm4' or an example-robot-data name",
    )
    p.add_argument(
        "--unloaded",
        action="extend",
        nargs="+",
        required=True,
        metavar="LOG",
        help="logs without it",
    )
    p.add_argument(
        "--loaded", action="extend", nargs="+", required=True, metavar="LOG", help="logs with it"
    )
    p.add_argument(
        "--payload-mass", type=float, required=True, metavar="KG", help="payload mass [kg]"
    )
    p.add_argument(
        "--link", required=True, help="the link the payload is fixed to (e.g. tool0, ee_link)"
    )
    p.add_argument(
        "--payload-com",
        type=_com,
        metavar="X,Y,Z",
        help="the payload's centre of mass in the link's frame [m], if known (default: estimated)",
    )
    p.add_argument("--report", metavar="GAINS.json", help="also write the result as JSON")
    p.add_argument(
        "--terms",
        type=_terms,
        default=DEFAULT_TERMS,
        metavar="TERM,...",
        help=f"joint terms of every joint (default {','.join(DEFAULT_TERMS)}; any of "
        f"{', '.join(_TERMS)})",
    )
    p.add_argument(
        "--filter",
        default="auto",
        metavar="SPEC",
        help="derivative filter (default auto: Harris, order 4, ~80 ms half-width)",
    )
    p.add_argument(
        "--solve",
        choices=("joint", "per-joint"),
        default="joint",
        help="joint (default: parameters shared by all joints, which ties their gains "
        "together) or per-joint (each joint on its own: only the payload scales it)",
    )
    add_log_options(p, effort="current")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid gains``."""
    inputs = [*args.unloaded, *args.loaded]
    if args.report is not None:
        check_not_input(args.report, [*inputs, args.urdf])

        parent = Path(args.report).parent
        if str(parent) and not parent.is_dir():
            raise InputError(f"{args.report}: directory {parent} does not exist; create it first")
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
    if robot.model_path is not None and args.report is not None:
        check_not_input(args.report, [robot.model_path])
    gains = identify_drive_gains(
        robot,
        args.unloaded,
        args.loaded,
        payload_mass=args.payload_mass,
        payload_link=args.link,
        payload_com=args.payload_com,
        terms=args.terms,
        filter=args.filter,
        solve="per_joint" if args.solve == "per-joint" else "joint",
        inputs=LogOptions(
            reader=reader_options(args),
            joint_map=parse_joint_map(args.joint_map) if args.joint_map else None,
            max_gap=args.max_gap,
        ),
    )
    print("\n".join(gains.lines()))
    if args.report is not None:
        with atomic_path(args.report) as tmp:
            tmp.write_text(json.dumps(gains.to_dict(), indent=2) + "\n", encoding="utf-8")
    return 0
