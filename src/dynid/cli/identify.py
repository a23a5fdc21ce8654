r"""``dynid identify``: identify a robot's dynamic parameters from logs; write the model file.

Example::

    dynid identify --model robot.urdf run1.csv run2.mcap --out robot_identified.urdf \
        --report report.json --validate held_out.csv --terms viscous+coulomb
"""

from __future__ import annotations

import argparse
from typing import Any

from dynid.cli import COMMANDS
from dynid.cli.gains import add_drive_gain_options, drive_gain_values
from dynid.cli.options import add_log_options, lock_option, reader_options
from dynid.dynamics.terms import FRICTION_MODELS, TERMS
from dynid.exceptions import InputError
from dynid.filters.spec import FILTER_SPEC_HELP
from dynid.logs import LogOptions, parse_joint_map
from dynid.model.robot import load_robot
from dynid.workflow.identify import METHODS, identify_robot
from dynid.workflow.report import IdentificationRefused

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``identify`` subcommand."""
    p = subparsers.add_parser(
        "identify",
        help=COMMANDS["identify"],
        description="Identify the dynamic parameters of a fixed-base URDF robot from logs of "
        "joint positions and torques (CSV, NPZ, ROS 1/2 bags): derivatives by the regressive "
        "differential filters, the torques passed through the same filter, physically "
        "consistent standard parameters by default. Writes a copy of the URDF carrying the "
        "identified <inertial> and <dynamics> values (everything else unchanged), prints a "
        "report (base parameters, standard errors, torque fit on training and --validate logs) "
        "and optionally writes it as JSON.",
    )
    p.add_argument(
        "--urdf",
        "--model",
        dest="urdf",
        required=True,
        help="robot: a URDF or MJCF file, 'arm4' (bundled) or an example-robot-data name (e.g. "
        "ur5); --model is the same option",
    )
    p.add_argument("logs", nargs="*", metavar="LOG", help="training logs (.csv, .npz, ROS bags)")
    p.add_argument(
        "--out",
        required=True,
        metavar="OUT",
        help="the identified model file to write, in the input's format (URDF or MJCF)",
    )
    p.add_argument("--report", metavar="REPORT.json", help="also write the report as JSON")
    p.add_argument(
        "--validate",
        action="extend",
        nargs="+",
        default=[],
        metavar="LOG",
        help="held-out logs: report how well the identified model predicts their torques",
    )
    p.add_argument(
        "--terms",
        default=None,
        metavar="TERMS",
        help="the joint terms of every joint: auto (default: chosen per joint from the data), "
        f"none, or some of {', '.join(TERMS)} joined by + or , (e.g. viscous+coulomb); "
        "the same as --friction/--armature, which it replaces",
    )
    p.add_argument(
        "--friction",
        choices=("auto", *FRICTION_MODELS),
        default="auto",
        help="joint friction: auto (default: each joint's terms - armature, viscous and "
        "Coulomb friction, offset, direction- and load-dependent friction, Stribeck - chosen "
        "from the data by cross-validation, reported with the reason), or a fixed model for "
        "every joint",
    )
    p.add_argument(
        "--armature",
        action="store_const",
        const=True,
        default=None,
        help="identify the rotor inertia of every joint (fixes the model: with it, --friction "
        "auto means none); written to MJCF, reported only for a URDF",
    )
    p.add_argument(
        "--filter",
        default="auto",
        metavar="SPEC",
        help=f"derivative filter: {FILTER_SPEC_HELP} (default auto: half-width and order "
        "chosen by rehearsing the identification on a synthetic copy of the logs)",
    )
    p.add_argument(
        "--method",
        "--estimator",
        dest="method",
        choices=METHODS,
        default="consistent",
        help="least-squares method: consistent (default: every body a physical rigid body), or "
        "unconstrained ordinary / weighted least squares of the base parameters (--estimator is "
        "the same option)",
    )
    add_log_options(p)
    add_drive_gain_options(p)
    p.add_argument(
        "--force",
        action="store_true",
        help="write the model even if the self-check refuses it (it predicts held-out "
        "torques worse than the input model, or fits the training torques poorly)",
    )
    p.add_argument(
        "--plots",
        metavar="DIR",
        help="write torque_fit.png (training, validation, residuals) and parameters.png "
        "(identified vs input URDF, ±2σ) into DIR",
    )
    p.set_defaults(func=run)


def terms_option(args: argparse.Namespace) -> str:
    """The joint terms ``--terms`` or ``--friction``/``--armature`` give (``"auto"``: chosen).

    Raises:
        InputError: ``--terms`` together with ``--friction`` or ``--armature``.
    """
    if args.terms is not None:
        if args.friction != "auto" or args.armature is not None:
            raise InputError("give --terms, or --friction/--armature, not both")
        return str(args.terms)
    if args.friction == "auto" and args.armature is None:
        return "auto"
    friction = "none" if args.friction == "auto" else args.friction
    chosen = [*(["armature"] if args.armature else []), *([] if friction == "none" else [friction])]
    return "+".join(chosen) or "none"


def run(args: argparse.Namespace) -> int:
    """Run ``dynid identify``."""
    if not args.logs:
        raise InputError(
            "no training logs: --validate takes every log that follows it; put the training "
            "logs before --validate"
        )
    robot = load_robot(args.urdf, lock=lock_option(args.lock))
    inputs = LogOptions(
        reader=reader_options(args),
        joint_map=parse_joint_map(args.joint_map) if args.joint_map else None,
        max_gap=args.max_gap,
        drive_gains=drive_gain_values(args, robot.joint_names),
    )
    try:
        report = identify_robot(
            robot,
            args.logs,
            validate=args.validate,
            out=args.out,
            report=args.report,
            plots=args.plots,
            terms=terms_option(args),
            filter=args.filter,
            method=args.method,
            inputs=inputs,
            force=args.force,
            progress=True,
        )
    except IdentificationRefused as err:
        # Identified, but the model was refused: show the report, then the error (exit code 2).
        print(err.report.table())
        raise
    print(report.table())
    return 0
