r"""``dynid identify``: identify a URDF robot's dynamic parameters from logs; write a new URDF.

Example::

    dynid identify --urdf robot.urdf run1.csv run2.mcap --out robot_identified.urdf \
        --report report.json --validate held_out.csv --friction viscous+coulomb
"""

from __future__ import annotations

import argparse
from typing import Any

from dynid.cli import COMMANDS
from dynid.cli.gains import add_drive_gain_options, drive_gain_values
from dynid.cli.options import add_log_options, lock_option, reader_options

__all__ = ["register", "run"]


def register(subparsers: Any) -> None:
    """Add the ``identify`` subcommand."""
    from dynid.filters.spec import FILTER_SPEC_HELP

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
    p.add_argument("logs", nargs="+", metavar="LOG", help="training logs (.csv, .npz, ROS bags)")
    p.add_argument("--out", required=True, metavar="IDENTIFIED.urdf", help="URDF to write")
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
        "--friction",
        choices=("auto", "none", "viscous", "coulomb", "viscous+coulomb"),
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
        "--estimator",
        choices=("consistent", "ols", "wls"),
        default="consistent",
        help="consistent (default: every body a physical rigid body), or unconstrained ordinary "
        "/ weighted least squares of the base parameters",
    )
    add_log_options(p)
    add_drive_gain_options(p)
    p.add_argument(
        "--force",
        action="store_true",
        help="write the URDF even if the self-check refuses the model (it predicts held-out "
        "torques worse than the input URDF, or fits the training torques poorly)",
    )
    p.add_argument(
        "--plots",
        metavar="DIR",
        help="write torque_fit.png (training, validation, residuals) and parameters.png "
        "(identified vs input URDF, ±2σ) into DIR",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``dynid identify``."""
    from dynid.logs import parse_joint_map
    from dynid.workflow.identify import identify_robot
    from dynid.workflow.report import IdentificationRefused

    try:
        report = identify_robot(
            args.urdf,
            args.logs,
            out=args.out,
            report=args.report,
            validate=args.validate,
            friction=args.friction,
            armature=args.armature,
            filter=args.filter,
            estimator=args.estimator,
            lock=lock_option(args.lock),
            joint_map=parse_joint_map(args.joint_map) if args.joint_map else None,
            reader=reader_options(args),
            max_gap=args.max_gap,
            plots=args.plots,
            progress=True,
            force=args.force,
            drive_gains=drive_gain_values(args, urdf=args.urdf),
        )
    except IdentificationRefused as err:
        # Identified, but the URDF was refused: show the report, then the error (exit code 2).
        print(err.report.table())
        raise
    print(report.table())
    return 0
